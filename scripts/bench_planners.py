#!/usr/bin/env python3
"""Seconds per run of every planner on every world, and as a multiple of the oracle's.

Runs each (world, method) a few times in this one process (no parallelism, so the numbers
are comparable within the run) and prints a table of mean seconds per run; a second table
gives each method's time as a multiple of the oracle's on the same world, and a third the
cost of the hot loops: microseconds per simulated primitive step (Q-learning training
steps, MCTS tree + rollout steps) against a bare ``World.step``.

    .venv/bin/python scripts/bench_planners.py                 # 2 runs, every world and method
    .venv/bin/python scripts/bench_planners.py --runs 1 --methods mcts5000,rrt10000 --worlds random
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mep_ros.core.baselines import FastSim
from mep_ros.core.methods import get_method, method_names
from mep_ros.core.world_file import load_world
from mep_ros.experiment.runner import DEFAULT_METHODS, DEFAULT_WORLDS, run_seed


def bare_step_us(world, n: int = 200_000) -> float:
    """Microseconds per ``World.step`` with uniformly random actions."""
    env = world.copy()
    env.reset(seed=0)
    rng = random.Random(0)
    acts = [rng.randrange(world.n_actions) for _ in range(n)]
    t0 = time.perf_counter()
    for a in acts:
        env.step(a)
    return 1e6 * (time.perf_counter() - t0) / n


def fastsim_step_us(world, n: int = 200_000) -> float:
    """Microseconds per ``FastSim.step`` (the method-call form of the planners' inlined
    transition)."""
    sim = FastSim(world)
    rng = random.Random(0)
    acts = [rng.randrange(world.n_actions) for _ in range(n)]
    s = world.initial_state
    t0 = time.perf_counter()
    for a in acts:
        s = sim.step(s, a, rng)
    return 1e6 * (time.perf_counter() - t0) / n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", default=",".join(DEFAULT_WORLDS))
    ap.add_argument("--methods", default=",".join(m for m in DEFAULT_METHODS))
    ap.add_argument("--runs", type=int, default=2, help="runs per cell (default 2)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    worlds = [w for w in args.worlds.split(",") if w]
    known = set(method_names())
    methods = [m for m in args.methods.split(",") if m]
    missing = [m for m in methods if m not in known]
    if missing:
        print(f"skipping unknown method(s): {', '.join(missing)}", file=sys.stderr)
        methods = [m for m in methods if m in known]
    if "oracle" not in methods:
        methods.append("oracle")
    secs: dict[tuple[str, str], float] = {}
    succ: dict[tuple[str, str], int] = {}
    per_step: dict[tuple[str, str], float] = {}
    for w in worlds:
        world = load_world(w)
        for m in methods:
            total = 0.0
            ok = 0
            work = 0
            inner = 0.0
            for r in range(args.runs):
                planner = get_method(m)
                t0 = time.perf_counter()
                res = planner.run(world.copy(), run_seed(args.seed, world.name, r))
                total += time.perf_counter() - t0
                ok += res.success
                if m == "qlearning":
                    work += res.train_steps
                    inner += res.train_seconds
                elif m.startswith("mcts"):
                    work += getattr(planner, "rollout_steps", 0)
                    inner += res.plan_seconds
            secs[w, m] = total / args.runs
            succ[w, m] = ok
            if work:
                per_step[w, m] = 1e6 * inner / work
            print(
                f"  {w:<10} {m:<10} {secs[w, m]:8.3f} s/run  ({ok}/{args.runs} success)",
                file=sys.stderr,
                flush=True,
            )

    width = max(len(m) for m in methods)
    print(f"\nSeconds per run (mean of {args.runs}; one process)\n")
    print(f"| {'method':<{width}} | " + " | ".join(f"{w:>10}" for w in worlds) + " | total |")
    print(f"|{'-' * (width + 2)}|" + "|".join("-" * 12 for _ in worlds) + "|-------|")
    for m in methods:
        row = [secs[w, m] for w in worlds]
        print(
            f"| {m:<{width}} | " + " | ".join(f"{x:10.3f}" for x in row) + f" | {sum(row):5.1f} |"
        )
    print("\nAs a multiple of the oracle's time on the same world\n")
    print(f"| {'method':<{width}} | " + " | ".join(f"{w:>10}" for w in worlds) + " |")
    print(f"|{'-' * (width + 2)}|" + "|".join("-" * 12 for _ in worlds) + "|")
    for m in methods:
        print(
            f"| {m:<{width}} | "
            + " | ".join(f"{secs[w, m] / max(secs[w, 'oracle'], 1e-9):10.1f}" for w in worlds)
            + " |"
        )
    print("\nHot loops: microseconds per simulated primitive step (and x bare World.step)\n")
    lw = max(width + 14, 24)
    print(f"| {'loop':<{lw}} | " + " | ".join(f"{w:>14}" for w in worlds) + " |")
    print(f"|{'-' * (lw + 2)}|" + "|".join("-" * 16 for _ in worlds) + "|")
    bare = {w: bare_step_us(load_world(w)) for w in worlds}
    fast = {w: fastsim_step_us(load_world(w)) for w in worlds}
    print(f"| {'World.step':<{lw}} | " + " | ".join(f"{bare[w]:14.3f}" for w in worlds) + " |")
    print(
        f"| {'FastSim.step':<{lw}} | "
        + " | ".join(f"{fast[w]:7.3f} ({fast[w] / bare[w]:3.1f}x)" for w in worlds)
        + " |"
    )
    for m in methods:
        if any((w, m) in per_step for w in worlds):
            label = "qlearning training step" if m == "qlearning" else f"{m} simulated step"
            print(
                f"| {label:<{lw}} | "
                + " | ".join(
                    (
                        f"{per_step[w, m]:7.3f} ({per_step[w, m] / bare[w]:3.1f}x)"
                        if (w, m) in per_step
                        else f"{'-':>14}"
                    )
                    for w in worlds
                )
                + " |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
