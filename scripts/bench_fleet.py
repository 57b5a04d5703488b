"""The fleet table of docs/fleet.md: N = 1, 2, 4 robots sharing one total of training steps, on one machine.

Each N is one ``Fleet`` run (``mep run --robots N``; N = 1 is the same code with one robot) in its own
process and DDS domain (LOCALHOST), the total ``--train-steps`` split across the robots, every
robot evaluated for ``--episodes`` episodes. Prints a markdown table; ``--json`` keeps the rows.

    .venv/bin/python scripts/bench_fleet.py --train-steps 5000 --episodes 10 --robots 1,2,4
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CODE = """
import sys
from mep_ros.orchestrator.fleet import Fleet
from mep_ros.orchestrator.session import Options
n, steps, episodes, seed, out, world = sys.argv[1:7]
opts = Options(world=world, train_steps=int(steps), episodes=int(episodes), seed=int(seed), out=out, record=False,
               plot=False)
sys.exit(Fleet(opts, int(n)).run())
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default="1,2,4")
    ap.add_argument("--train-steps", type=int, default=5000)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--world", default="mining")
    ap.add_argument("--domain", type=int, default=178)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--out", type=Path, default=Path(tempfile.mkdtemp(prefix="bench_fleet_")))
    a = ap.parse_args()
    rows = []
    for n in (int(x) for x in a.robots.split(",")):
        out = a.out / f"n{n}"
        env = dict(os.environ, ROS_DOMAIN_ID=str(a.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   PYTHONPATH=str(REPO))
        env.pop("ROS_STATIC_PEERS", None)
        p = subprocess.run([sys.executable, "-c", CODE, str(n), str(a.train_steps), str(a.episodes), str(a.seed),
                            str(out), a.world], env=env, capture_output=True, text=True, timeout=3600)
        (a.out / f"n{n}.log").write_text(p.stdout + p.stderr)
        if p.returncode != 0:
            print(f"N={n}: exit {p.returncode}, see {a.out / f'n{n}.log'}", file=sys.stderr)
            continue
        res = json.loads((out / "results.json").read_text())
        r1 = res["per_robot"][0]
        pooled = res["pooled"]
        rows.append({"robots": n, "train_steps_each": r1["train"]["steps"],
                     "train_wall_seconds": res["train_wall_seconds"],
                     "robot1_successes": r1["successes"], "robot1_mean_steps": r1["mean_steps_success"],
                     "pooled_successes": pooled["successes"], "pooled_episodes": a.episodes * n,
                     "pooled_mean_steps": pooled["mean_steps_success"],
                     "peer_observations_robot1": r1.get("peer_observations")})
        print(f"N={n}: training wall {res['train_wall_seconds']:.1f} s", file=sys.stderr)
    print(f"| robots | steps each (total {a.train_steps}) | training wall time | robot1 success | robot1 steps "
          "| all robots success | all robots steps |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        st = "--" if r["robot1_mean_steps"] is None else f"{r['robot1_mean_steps']:.1f}"
        ps = "--" if r["pooled_mean_steps"] is None else f"{r['pooled_mean_steps']:.1f}"
        print(f"| {r['robots']} | {r['train_steps_each']} | {r['train_wall_seconds']:.1f} s | "
              f"{r['robot1_successes']}/{a.episodes} | {st} | {r['pooled_successes']}/{r['pooled_episodes']} | {ps} |")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
