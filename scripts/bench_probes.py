#!/usr/bin/env python3
"""What training's optimistic goal plans cost: CPU seconds of mep_plus training with
``goal_probes`` on (the default) and off, per world, and the ratio; with ``--baseline REV`` the same
trainings of the learner at git revision REV beside this tree's (each in its own process).

Usage: scripts/bench_probes.py [--worlds mining,mining_v2,baking,random] [--steps 300,3000]
       [--seeds 4] [--seed 0] [--baseline REV]
Ratios are measured within one run, so they hold on a shared, noisy machine.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from benchkit import tree_at

ROOT = Path(__file__).resolve().parent.parent

#: run in a fresh process with the tree under test first on sys.path: CPU seconds of the trainings
CHILD = """
import json, sys, time
from mep_ros.core.learner import MepAgent, MepConfig
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import load_world
world, probes = sys.argv[1], float(sys.argv[5])
steps, seeds, seed0 = (int(x) for x in sys.argv[2:5])
w0 = load_world(world)
cfg = MepConfig(goal_probes=probes)
t = time.process_time()
for seed in range(seed0, seed0 + seeds):
    agent = MepAgent(LocalPort(w0.copy()).interface, cfg, seed)
    w = w0.copy()
    w.reset(seed=seed)
    agent.train(LocalPort(w), steps)
print(json.dumps(time.process_time() - t))
"""


def train_seconds(
    tree: Path, world: str, steps: int, seeds: int, seed: int, probes: float
) -> float:
    """CPU seconds of ``seeds`` trainings of ``steps`` steps in ``world`` by the learner of
    ``tree``."""
    out = subprocess.run(
        [sys.executable, "-c", CHILD, world, str(steps), str(seeds), str(seed), str(probes)],
        check=True,
        capture_output=True,
        text=True,
        cwd=tree,
        env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"},
    )
    return float(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", default="mining,mining_v2,baking,random")
    ap.add_argument("--steps", default="300,3000", help="training budgets, comma-separated")
    ap.add_argument("--seeds", type=int, default=4, help="trainings per cell")
    ap.add_argument("--seed", type=int, default=0, help="the first seed")
    ap.add_argument("--baseline", help="a git revision to measure beside this tree")
    a = ap.parse_args()
    trees = [("now", ROOT)]
    tmp = Path(tempfile.mkdtemp(prefix="bench_probes_"))
    if a.baseline:
        trees.insert(
            0, (a.baseline, Path(tree_at(str(ROOT), a.baseline, tmp, "bench_probes: --baseline")))
        )
    try:
        head = "| world | steps | " + " | ".join(
            f"{name} probes on (s) | {name} off (s) | {name} on/off" for name, _ in trees
        )
        print(head + (" | now/baseline (probes on) |" if a.baseline else " |"))
        print("|---" * (2 + 3 * len(trees) + (1 if a.baseline else 0)) + "|")
        for world in a.worlds.split(","):
            for steps in (int(s) for s in a.steps.split(",")):
                cells, on = [], []
                for _, tree in trees:
                    t_on = train_seconds(tree, world, steps, a.seeds, a.seed, 0.5)
                    t_off = train_seconds(tree, world, steps, a.seeds, a.seed, 0.0)
                    on.append(t_on)
                    cells += [f"{t_on:.2f}", f"{t_off:.2f}", f"{t_on / t_off:.2f}x"]
                extra = f" {on[1] / on[0]:.2f}x |" if a.baseline else ""
                print(f"| {world} | {steps} | " + " | ".join(cells) + " |" + extra, flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
