#!/usr/bin/env python3
"""MEP cost benchmark: training cost per primitive step of every named variant, also as a multiple
of the bare world step, and the decision cost (arm selection, batched P + UCB) as a skill's arm
count grows (10, 100, 1000).

With ``--scale``: training cost per step and peak memory against the world's size instead: Mining
(22 actions) and generated worlds of 300, 1,000, 2,400 and 6,000 actions
(``generator.wide_world_dict``, about 8.7 actions per feature: 2,400 actions over 276 features),
mep_plus, each training in its own process; with ``--baseline REV`` the same trainings of the
learner at git revision REV run alternately with this tree's (or, with ``--at REV2``, with those of
revision REV2), and the table shows both side by side.

Usage: scripts/bench_learner.py [--world mining[,mining_v2,...]] [--steps 5000] [--seed 0]
       scripts/bench_learner.py --scale [--steps 1000] [--sizes 22,300,1000,2400,6000] [--baseline
       REV] [--at REV]
Ratios are measured within one run, so they hold on a shared, noisy machine.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchkit import tree_at

from mep_ros.core.learner import VARIANTS, MepAgent, MepConfig
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import load_world


def bare_step_seconds(world, n: int, seed: int) -> float:
    rng = random.Random(seed)
    w = world.copy()
    w.reset(seed=seed)
    acts = [rng.randrange(w.n_actions) for _ in range(n)]
    t0 = time.perf_counter()
    for i, a in enumerate(acts):
        w.step(a)
        if i % world.episode_length == 0:
            w.reset()
    return (time.perf_counter() - t0) / n


def decision_seconds(world, n_arms: int, model: str, seed: int, reps: int = 50) -> float:
    rng = random.Random(seed)
    port = LocalPort(world.copy())
    cfg = MepConfig.paper().replace(success_model=model, max_arms=max(64, n_arms + 1), epsilon=0.0)
    ag = MepAgent(port.interface, cfg, seed)
    sk = ag.skills[(world.n_features - 1, 1)]
    d = world.n_features
    while len(sk.arms) < n_arms:
        arm = tuple(rng.randrange(world.n_actions) for _ in range(rng.randint(1, 6)))
        if arm in sk.arms:
            continue
        ag.arms.add_arm(sk, arm, 0, None, initial=False)
        for _ in range(24):  # a dataset with both classes, so every arm has a fitted model
            s = rng.getrandbits(d)
            ag.arms.update(sk, arm, s, bool(s & 1))
    state = rng.getrandbits(d)
    ag.selector.select(sk, state, False, [])  # fits models and builds the batch predictor once
    t0 = time.perf_counter()
    for _ in range(reps):
        ag.selector.select(sk, state, False, [])
    return (time.perf_counter() - t0) / reps


#: --scale: actions -> features of the generated worlds (22: Mining itself)
SCALE_FEATURES = {300: 35, 1000: 115, 2400: 276, 6000: 690}


def scale_worker(world_file: str, steps: int, seed: int) -> None:
    """One training in this process: print ms per step, peak RSS and the library's size as one JSON
    line."""
    import sklearn.linear_model  # (imported by the first model fit: seconds, not training)
    import sklearn.svm  # noqa: F401

    w = load_world(world_file)
    w.reset(seed=seed)
    port = LocalPort(w)
    ag = MepAgent(port.interface, VARIANTS["mep_plus"], seed)
    t0, c0 = time.perf_counter(), time.process_time()
    rep = ag.train(port, steps)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    if isinstance(rep, dict):  # a --baseline revision from before the typed report
        rep = argparse.Namespace(**rep)
    n = max(1, rep.steps)
    print(
        json.dumps(
            {
                "ms": dt / n * 1e3,
                "cpu_ms": dc / n * 1e3,
                "steps": rep.steps,
                "arms": rep.arms,
                "skills": rep.skills,
                "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            }
        )
    )


def scale(args: argparse.Namespace) -> int:
    import yaml

    from mep_ros.core.generator import wide_world_dict

    tmp = Path(tempfile.mkdtemp(prefix="bench_learner_"))
    repo = str(Path(__file__).resolve().parents[1])

    def tree_of(rev: str, option: str) -> str:
        return tree_at(repo, rev, tmp, f"bench_learner: {option}")

    trees = {f"at {args.at}": tree_of(args.at, "--at")} if args.at else {"this tree": repo}
    if args.baseline:
        trees = {f"at {args.baseline}": tree_of(args.baseline, "--baseline"), **trees}
    sizes = [int(x) for x in args.sizes.split(",")]
    rows = []
    for n in sizes:
        if n == 22:
            label, wf = "mining", "mining"
        else:
            feats = SCALE_FEATURES.get(n, max(22, round(n / 8.7)))
            label, wf = f"wide {feats}x{n}", str(tmp / f"wide_{n}.yaml")
            Path(wf).write_text(yaml.safe_dump(wide_world_dict(feats, n, 1)), encoding="utf-8")
        res = {}
        for name, root in trees.items():  # alternately, world by world
            env = dict(os.environ, PYTHONPATH=root)
            out = subprocess.run(
                [
                    sys.executable,
                    __file__,
                    "--scale-worker",
                    wf,
                    "--steps",
                    str(args.steps),
                    "--seed",
                    str(args.seed),
                ],
                env=env,
                cwd=tmp,
                capture_output=True,
                text=True,
            )
            if out.returncode:
                sys.exit(
                    f"bench_learner: the {name} training on {label} failed: "
                    f"{out.stderr.strip()[-400:]}"
                )
            res[name] = json.loads(out.stdout.strip().splitlines()[-1])
            print(
                f"  {label}, {name}: {res[name]['ms']:.2f} ms/step ({res[name]['cpu_ms']:.2f} "
                f"CPU), "
                f"{res[name]['rss_mb']:.0f} MB",
                flush=True,
            )
        rows.append((label, n, res))
    names = list(trees)
    print(
        f"\nbench_learner --scale: mep_plus, {args.steps} training steps, seed {args.seed}; CPU "
        f"ms per step (the "
        "process's CPU time: what a busy machine changes least), wall ms per step, peak RSS"
    )
    head = " | ".join(f"{x} CPU ms/step | wall | MB" for x in names)
    print(f"| world | actions | {head} |" + (" speed-up |" if len(names) > 1 else ""))
    print("|---|---|" + "---|---|---|" * len(names) + ("---|" if len(names) > 1 else ""))
    for label, n, res in rows:
        cells = " | ".join(
            f"{res[x]['cpu_ms']:.2f} | {res[x]['ms']:.2f} | {res[x]['rss_mb']:.0f}" for x in names
        )
        extra = (
            f" {res[names[0]]['cpu_ms'] / res[names[-1]]['cpu_ms']:.1f}x |"
            if len(names) > 1
            else ""
        )
        print(f"| {label} | {n} | {cells} |{extra}")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="mining")
    ap.add_argument(
        "--steps", type=int, default=None, help="training steps (default 5000; --scale: 1000)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--scale",
        action="store_true",
        help="training cost and memory against the number of actions",
    )
    ap.add_argument(
        "--sizes", default="22,300,1000,2400,6000", help="--scale: action counts (22 = Mining)"
    )
    ap.add_argument(
        "--baseline",
        metavar="REV",
        help="--scale: also the learner at git revision REV, alternately",
    )
    ap.add_argument(
        "--at", metavar="REV", help="--scale: the learner at git revision REV instead of this tree"
    )
    ap.add_argument("--scale-worker", metavar="WORLD", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.scale_worker:
        scale_worker(args.scale_worker, args.steps or 1000, args.seed)
        return 0
    if args.scale:
        args.steps = args.steps or 1000
        return scale(args)
    args.steps = args.steps or 5000
    for wname in args.world.split(","):
        world = load_world(wname)
        bare = bare_step_seconds(world, 50_000, args.seed)
        for name, cfg in VARIANTS.items():
            w = world.copy()
            w.reset(seed=args.seed)
            port = LocalPort(w)
            ag = MepAgent(port.interface, cfg, args.seed)
            t0 = time.perf_counter()
            rep = ag.train(port, args.steps)
            dt = time.perf_counter() - t0
            per = dt / max(1, rep.steps)
            print(
                f"{wname} {name}: {rep.steps} training steps in {dt:.2f} s = {per * 1e3:.3f} "
                f"ms/step "
                f"= {per / bare:.0f}x the bare world step ({bare * 1e6:.2f} us); {rep.arms} "
                f"arms, "
                f"{rep.skills} skills",
                flush=True,
            )
    world = load_world(args.world.split(",")[0])
    for model in ("svm", "logistic", "beta"):
        row = []
        for k in (10, 100, 1000):
            row.append(f"{k} arms {decision_seconds(world, k, model, args.seed) * 1e3:.2f} ms")
        print(f"decision cost ({model}, batched P + UCB): " + ", ".join(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
