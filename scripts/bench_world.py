#!/usr/bin/env python3
"""Benchmark: primitive steps per second of the world engine on each built-in world.

Measures three paths, each over random actions (seeded): ``World.step`` (the environment, with
its StepInfo), ``World.simulate`` (planners' noisy simulator) and ``World.apply`` (noise-free).
Prints medians over repetitions and ratios within this run (the machine is shared; compare
ratios, not absolute numbers).

    python scripts/bench_world.py [--steps 200000] [--reps 5]
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

from mep_ros.core.world_file import builtin_worlds, load_world


def bench(world, steps: int, reps: int) -> dict[str, float]:
    acts = [random.Random(1).randrange(world.n_actions) for _ in range(1)]  # warm
    pick = random.Random(1)
    acts = [pick.randrange(world.n_actions) for _ in range(steps)]
    out = {}
    for label in ("step", "simulate", "apply"):
        rates = []
        for r in range(reps):
            world.reset(seed=r)
            rng = random.Random(r)
            t = time.perf_counter()
            if label == "step":
                step = world.step
                for i, a in enumerate(acts):
                    step(a)
                    if i % 50 == 49:
                        world.reset()
            elif label == "simulate":
                sim, s, s0 = world.simulate, world.initial_state, world.initial_state
                for i, a in enumerate(acts):
                    s = sim(s, a, rng)
                    if i % 50 == 49:
                        s = s0
            else:
                ap, s, s0 = world.apply, world.initial_state, world.initial_state
                for i, a in enumerate(acts):
                    s = ap(s, a)
                    if i % 50 == 49:
                        s = s0
            rates.append(steps / (time.perf_counter() - t))
        out[label] = statistics.median(rates)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=200_000, help="steps per repetition (default 200000)")
    ap.add_argument("--reps", type=int, default=5, help="repetitions; the median is reported (default 5)")
    ap.add_argument("--worlds", default=",".join(sorted(builtin_worlds())), help="comma-separated worlds")
    args = ap.parse_args()
    print(f"{'world':<10} {'step/s':>12} {'simulate/s':>12} {'apply/s':>12} {'step us':>8} {'apply/step':>10}")
    for name in args.worlds.split(","):
        r = bench(load_world(name), args.steps, args.reps)
        print(f"{name:<10} {r['step']:>12,.0f} {r['simulate']:>12,.0f} {r['apply']:>12,.0f} "
              f"{1e6 / r['step']:>8.2f} {r['apply'] / r['step']:>10.2f}x")


if __name__ == "__main__":
    main()
