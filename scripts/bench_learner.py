#!/usr/bin/env python3
"""MEP cost benchmark: training cost per primitive step of every named variant, also as a multiple of the bare
world step, and the decision cost (arm selection, batched P + UCB) as a skill's arm count grows (10, 100, 1000).

Usage: scripts/bench_learner.py [--world mining[,mining_v2,...]] [--steps 5000] [--seed 0]
Ratios are measured within one run, so they hold on a shared, noisy machine.
"""

from __future__ import annotations

import argparse
import random
import time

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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="mining")
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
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
            per = dt / max(1, rep["steps"])
            print(f"{wname} {name}: {rep['steps']} training steps in {dt:.2f} s = {per * 1e3:.3f} ms/step "
                  f"= {per / bare:.0f}x the bare world step ({bare * 1e6:.2f} us); {rep['arms']} arms, "
                  f"{rep['skills']} skills", flush=True)
    world = load_world(args.world.split(",")[0])
    for model in ("svm", "logistic", "beta"):
        row = []
        for k in (10, 100, 1000):
            row.append(f"{k} arms {decision_seconds(world, k, model, args.seed) * 1e3:.2f} ms")
        print(f"decision cost ({model}, batched P + UCB): " + ", ".join(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
