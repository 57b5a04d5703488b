#!/usr/bin/env python3
"""Benchmark: primitive steps per second of the world engine, and World.step against LPH's
GraphEnv.step.

Measures three paths, each over random actions (seeded): ``World.step`` (the environment, with
its StepInfo), ``World.simulate`` (planners' noisy simulator) and ``World.apply`` (noise-free).
Prints medians over repetitions and ratios within this run (the machine is shared; compare
ratios, not absolute numbers).

With ``--lph DIR`` (a checkout of the LPH authors' public code, "Learning to Plan Hierarchically
from Curriculum", Morere et al. 2019: the folder that holds ``lph/``), it also times their
``GraphEnv.step`` on the same worlds (their condition encoding: a tuple is AND, a list is OR),
noise 0.05 in both, the same action sequence, the two timed alternately repetition by repetition,
and prints the ratio. Their code imports ``gym`` only for the base class and the space objects
(its ``step`` never touches them); when ``gym`` is not installed, a module with those three names
stands in for it. Only worlds whose every action ``i`` sets feature ``i`` from positive literals
(mining, baking, random) can be written in their encoding.

    python scripts/bench_world.py [--steps 200000] [--reps 5] [--lph DIR]
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
import types
from pathlib import Path

from mep_ros.core.world_file import builtin_worlds, load_world

RESET_EVERY = 50


def actions(world, steps: int) -> list[int]:
    pick = random.Random(1)
    return [pick.randrange(world.n_actions) for _ in range(steps)]


def time_step(world, acts: list[int], seed: int) -> float:
    world.reset(seed=seed)
    step, reset = world.step, world.reset
    t = time.perf_counter()
    for i, a in enumerate(acts):
        step(a)
        if i % RESET_EVERY == RESET_EVERY - 1:
            reset()
    return len(acts) / (time.perf_counter() - t)


def bench(world, steps: int, reps: int) -> dict[str, float]:
    acts = actions(world, steps)
    out = {}
    for label in ("step", "simulate", "apply"):
        rates = []
        for r in range(reps):
            if label == "step":
                rates.append(time_step(world, acts, r))
                continue
            rng = random.Random(r)
            t = time.perf_counter()
            if label == "simulate":
                sim, s, s0 = world.simulate, world.initial_state, world.initial_state
                for i, a in enumerate(acts):
                    s = sim(s, a, rng)
                    if i % RESET_EVERY == RESET_EVERY - 1:
                        s = s0
            else:
                ap, s, s0 = world.apply, world.initial_state, world.initial_state
                for i, a in enumerate(acts):
                    s = ap(s, a)
                    if i % RESET_EVERY == RESET_EVERY - 1:
                        s = s0
            rates.append(steps / (time.perf_counter() - t))
        out[label] = statistics.median(rates)
    return out


# ------------------------------------------------------------------------------------------ LPH's
# GraphEnv
def import_graph_env(folder: str):
    """LPH's ``GraphEnv`` class from a checkout at ``folder`` (a ``gym`` stand-in when gym is
    missing)."""
    root = Path(folder)
    if not (root / "lph" / "envs" / "AbsEnv.py").is_file():
        sys.exit(
            f"bench_world: --lph {str(folder)[:200]!r}: no lph/envs/AbsEnv.py there (expected a "
            f"checkout of "
            "the LPH authors' code)"
        )
    try:
        import gym
    except ImportError:
        gym = types.ModuleType("gym")
        spaces = types.ModuleType("gym.spaces")
        discrete = types.ModuleType("gym.spaces.discrete")
        multi = types.ModuleType("gym.spaces.multi_discrete")
        gym.Env = type("Env", (), {})
        discrete.Discrete = type("Discrete", (), {"__init__": lambda self, n: None})
        multi.MultiDiscrete = type("MultiDiscrete", (), {"__init__": lambda self, nvec: None})
        gym.spaces = spaces
        sys.modules.update(
            {
                "gym": gym,
                "gym.spaces": spaces,
                "gym.spaces.discrete": discrete,
                "gym.spaces.multi_discrete": multi,
            }
        )
    sys.path.insert(0, str(root))
    from lph.envs.AbsEnv import GraphEnv

    return GraphEnv


def lph_conditions(world) -> list | None:
    """The world's conditions in LPH's encoding (tuple = AND, list = OR), or ``None`` if it has no
    such form."""
    out = []
    for i, a in enumerate(world.actions):
        e = a.effect
        if a.primary != i or e.set_mask != 1 << i or e.clear_mask or e.toggle_mask:
            return None
        terms = []
        for mask, want in a.dnf:
            if mask != want:
                return None  # a negative literal
            terms.append(tuple(f for f in range(world.n_features) if mask >> f & 1))
        if terms == [()]:
            out.append(())
        elif len(terms) == 1:
            out.append(terms[0])
        elif all(len(t) == 1 for t in terms):
            out.append([t[0] for t in terms])
        else:
            out.append(list(terms))
    return out


def time_lph(env, acts: list[int], seed: int) -> float:
    import numpy as np

    np.random.seed(seed)
    env.reset()
    step, reset = env.step, env.reset
    t = time.perf_counter()
    for i, a in enumerate(acts):
        step(a)
        if i % RESET_EVERY == RESET_EVERY - 1:
            reset()
    return len(acts) / (time.perf_counter() - t)


def versus_lph(graph_env, name: str, steps: int, reps: int) -> None:
    world = load_world(name)
    conds = lph_conditions(world)
    if conds is None:
        print(f"{name:<10} (not expressible in LPH's encoding: skipped)")
        return
    env = graph_env(conds, [], noise_prob=world.noise.p)
    acts = actions(world, steps)
    ours, theirs = [], []
    for r in range(reps):  # alternately, so both see the same load
        ours.append(time_step(world, acts, r))
        theirs.append(time_lph(env, acts, r))
    o, t = statistics.median(ours), statistics.median(theirs)
    ratios = sorted(a / b for a, b in zip(ours, theirs))
    print(
        f"{name:<10} {1e6 / o:>9.3f} {1e6 / t:>10.2f} {o / t:>7.1f}x   "
        f"({ratios[0]:.1f}-{ratios[-1]:.1f}x over "
        f"{reps} alternating reps, noise {world.noise.p})"
    )


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--steps", type=int, default=200_000, help="steps per repetition (default 200000)"
    )
    ap.add_argument(
        "--reps", type=int, default=5, help="repetitions; the median is reported (default 5)"
    )
    ap.add_argument(
        "--worlds", default=",".join(sorted(builtin_worlds())), help="comma-separated worlds"
    )
    ap.add_argument(
        "--lph",
        metavar="DIR",
        help="a checkout of the LPH authors' code: also time their GraphEnv.step",
    )
    args = ap.parse_args()
    names = args.worlds.split(",")
    print(
        f"{'world':<10} {'step/s':>12} {'simulate/s':>12} {'apply/s':>12} {'step us':>8} "
        f"{'apply/step':>10}"
    )
    for name in names:
        r = bench(load_world(name), args.steps, args.reps)
        print(
            f"{name:<10} {r['step']:>12,.0f} {r['simulate']:>12,.0f} {r['apply']:>12,.0f} "
            f"{1e6 / r['step']:>8.2f} {r['apply'] / r['step']:>10.2f}x"
        )
    if args.lph:
        graph_env = import_graph_env(args.lph)
        print(
            f"\n{'world':<10} {'World us':>9} {'GraphEnv us':>10} {'speedup':>8}   (World.step vs "
            f"LPH GraphEnv.step)"
        )
        for name in names:
            versus_lph(graph_env, name, args.steps, args.reps)


if __name__ == "__main__":
    main()
