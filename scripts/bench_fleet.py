"""The fleet table of docs/fleet.md: N = 1, 2, 4 robots sharing one total of training steps, on one
machine.

Each N is ``--seeds`` ``Fleet`` runs (``mep run --robots N``; N = 1 is the same code with one robot)
in its own process and DDS domain (LOCALHOST), the total ``--train-steps`` split across the robots,
every robot evaluated for ``--episodes`` episodes. Prints a markdown table; ``--json`` keeps the
rows.

    .venv/bin/python scripts/bench_fleet.py --train-steps 5000 --episodes 10 --robots 1,2,4 --seeds
    5
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CODE = """
import sys
from mep_ros.orchestrator import Fleet, Options
n, steps, episodes, seed, out, world = sys.argv[1:7]
opts = Options(world=world, train_steps=int(steps), episodes=int(episodes), seed=int(seed),
               out=out, record=False, plot=False)
sys.exit(Fleet(opts, int(n)).run())
"""


def _run(n: int, seed: int, a: argparse.Namespace) -> dict | None:
    out = a.out / f"n{n}_s{seed}"
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(a.domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONPATH=str(REPO),
    )
    env.pop("ROS_STATIC_PEERS", None)
    # Its own process group: Ctrl-C reaches it once, from here, and it gets the time to stop its
    # nodes (subprocess.run kills a child 0.25 s after a KeyboardInterrupt, which left the robots'
    # nodes running).
    p = subprocess.Popen(
        [
            sys.executable,
            "-c",
            CODE,
            str(n),
            str(a.train_steps),
            str(a.episodes),
            str(seed),
            str(out),
            a.world,
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        log, _ = p.communicate(timeout=3600)
    except (
        BaseException
    ):  # Ctrl-C, or the hour is up: the fleet stops its nodes, then this script stops
        p.send_signal(signal.SIGINT)
        try:
            p.wait(60)
        except subprocess.TimeoutExpired:
            p.kill()
        raise
    (a.out / f"n{n}_s{seed}.log").write_text(log)
    if p.returncode != 0:
        print(
            f"N={n} seed {seed}: exit {p.returncode}, see {a.out / f'n{n}_s{seed}.log'}",
            file=sys.stderr,
        )
        return None
    res = json.loads((out / "results.json").read_text())
    print(
        f"N={n} seed {seed}: training wall {res['train_wall_seconds']:.1f} s, "
        f"{res['pooled']['successes']}/{a.episodes * n} episodes reached the goal",
        file=sys.stderr,
    )
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="1,2,4")
    ap.add_argument("--train-steps", type=int, default=5000)
    ap.add_argument(
        "--episodes", type=int, default=10, help="evaluation episodes per robot and seed"
    )
    ap.add_argument(
        "--seed", type=int, default=0, help="first seed (robot k of a run uses seed + k - 1)"
    )
    ap.add_argument(
        "--seeds", type=int, default=1, help="runs per N, seeds seed .. seed + seeds - 1"
    )
    ap.add_argument("--world", default="mining")
    ap.add_argument("--domain", type=int, default=178)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--out", type=Path, default=Path(tempfile.mkdtemp(prefix="bench_fleet_")))
    a = ap.parse_args()
    from mep_ros.experiment.table import wilson_interval

    rows = []
    for n in (int(x) for x in a.robots.split(",")):
        runs = [r for r in (_run(n, a.seed + k, a) for k in range(a.seeds)) if r is not None]
        if not runs:
            continue
        r1 = [r["per_robot"][0] for r in runs]
        pooled = [r["pooled"] for r in runs]
        walls = sorted(r["train_wall_seconds"] for r in runs)

        def steps(summaries: list[dict]) -> float | None:
            ok = [(s["mean_steps_success"], s["successes"]) for s in summaries if s["successes"]]
            total = sum(k for _, k in ok)
            return sum(m * k for m, k in ok) / total if total else None

        rows.append(
            {
                "robots": n,
                "runs": len(runs),
                "train_steps_each": r1[0]["train"]["steps"],
                "train_wall_seconds_median": walls[len(walls) // 2],
                "train_wall_seconds": walls,
                "robot1_successes": sum(x["successes"] for x in r1),
                "robot1_episodes": a.episodes * len(runs),
                "robot1_mean_steps": steps(r1),
                "pooled_successes": sum(x["successes"] for x in pooled),
                "pooled_episodes": a.episodes * n * len(runs),
                "pooled_mean_steps": steps(pooled),
                "peer_observations_robot1": [x.get("peer_observations") for x in r1],
            }
        )
    print(
        f"| robots | steps each (total {a.train_steps}) | runs | training wall time (median) | "
        f"robot 1 success "
        "[95 % Wilson] | robot 1 steps | all robots success [95 % Wilson] | all robots steps |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        st = "--" if r["robot1_mean_steps"] is None else f"{r['robot1_mean_steps']:.1f}"
        ps = "--" if r["pooled_mean_steps"] is None else f"{r['pooled_mean_steps']:.1f}"
        lo1, hi1 = wilson_interval(r["robot1_successes"], r["robot1_episodes"])
        lo, hi = wilson_interval(r["pooled_successes"], r["pooled_episodes"])
        print(
            f"| {r['robots']} | {r['train_steps_each']} | {r['runs']} | "
            f"{r['train_wall_seconds_median']:.1f} s | "
            f"{r['robot1_successes']}/{r['robot1_episodes']} [{lo1:.2f}, {hi1:.2f}] | {st} | "
            f"{r['pooled_successes']}/{r['pooled_episodes']} [{lo:.2f}, {hi:.2f}] | {ps} |"
        )
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print(
            "bench_fleet: interrupted (the running fleet stopped its nodes first)", file=sys.stderr
        )
        sys.exit(130)
