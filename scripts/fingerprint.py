"""Fingerprints of learned libraries on fixed seeds: the "same learned libraries" check.

Trains the learner in process (``MepAgent.train`` over a ``LocalPort``) on the built-in worlds
and a generated deep world, seeds 1-3, then pursues each world's goal and asks ``propose`` of
every skill at the initial state. Prints one line per world/seed/variant: the sha256 of the
library's canonical JSON (``to_dict``, sorted keys), the training report (seconds left out) and
the pursuit outcomes; the last line hashes all lines. Two trees learn the same when the outputs
are identical::

    .venv/bin/python scripts/fingerprint.py > /tmp/now.txt && diff /tmp/now.txt base.txt

``--tree DIR`` imports ``mep_ros`` from another checkout (e.g. a ``git worktree`` of an older
commit) instead of the installed one. ``--baselines`` prints the baselines' runs instead (the
experiment table's methods by name: each run's result without its wall seconds). Each takes
under a minute on one core.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import asdict, is_dataclass
from typing import Any


def _use_tree(argv: list[str]) -> None:
    """``--tree DIR``: import ``mep_ros`` from DIR (the editable install's finder goes first)."""
    if "--tree" not in argv:
        return
    tree = argv[argv.index("--tree") + 1]
    keep = [f for f in sys.meta_path if "__editable__" not in getattr(f, "__module__", "")]
    sys.meta_path[:] = keep
    sys.path.insert(0, tree)


_use_tree(sys.argv)

from mep_ros.core.generator import deep_world  # noqa: E402 - after --tree
from mep_ros.core.learner.agent import MepAgent  # noqa: E402
from mep_ros.core.learner.config import VARIANTS  # noqa: E402
from mep_ros.core.port import LocalPort  # noqa: E402
from mep_ros.core.world_file import load_world  # noqa: E402

#: (world, training steps) of each case; the generated world is drawn from a fixed seed.
WORLDS = (("mining", 1500), ("mining_v2", 1200), ("baking", 1000), ("random", 800), ("deep", 800))
SEEDS = (1, 2, 3)
#: the training report's fields printed (its wall seconds left out)
REPORT_KEYS = ("arms", "cancelled", "episodes", "skills", "steps", "stop")


def _sha(data: Any) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(value: Any) -> dict[str, Any]:
    """A result as a dict: a dict, a dataclass's ``to_dict`` (when it has one) or its fields."""
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if is_dataclass(value):
        return asdict(value)
    return dict(value)


def _world(name: str) -> Any:
    return deep_world(7) if name == "deep" else load_world(name)


def case(name: str, steps: int, seed: int, variant: str, until_learned: bool) -> str:
    """One world/seed/variant: train, pursue the goal twice, propose every skill; one line."""
    world = _world(name)
    train_world = world.copy()
    train_world.reset(seed=1000 + seed)
    port = LocalPort(train_world)
    agent = MepAgent(port.interface, VARIANTS[variant], seed)
    report = _plain(agent.train(port, steps, until_learned=until_learned))
    report = {k: report[k] for k in REPORT_KEYS}
    outcomes = []
    for k in range(2):
        eval_world = world.copy()
        eval_world.reset(seed=2000 + 10 * seed + k)
        res = _plain(agent.pursue(dict(world.goal), LocalPort(eval_world), world.episode_length))
        outcomes.append(f"{'ok' if res['success'] else 'no'}/{res['steps']}/{_sha(res)[:8]}")
    proposals = [_plain(agent.propose(s, world.initial_state)) for s in agent.skill_names()]
    lib = _sha(agent.to_dict())
    rep = ",".join(f"{k}={report[k]}" for k in sorted(report))
    return (
        f"{name:<9} seed {seed} {variant:<8} ul={int(until_learned)} lib {lib} "
        f"train[{rep}] pursue {' '.join(outcomes)} propose {_sha(proposals)[:8]}"
    )


#: (method, worlds) of ``--baselines``
BASELINES = (
    ("qlearning", ("mining",)),
    ("mcts100", ("mining", "baking")),
    ("rrt1000", ("mining", "baking")),
    ("oracle", ("mining", "baking")),
    ("random", ("mining",)),
)


def baselines() -> list[str]:
    """One line per baseline run: the result's fields but its seconds, hashed."""
    try:
        from mep_ros.core.methods import get_method
    except ImportError:  # a tree from before the registry's rename
        from mep_ros.core.planners import get_planner as get_method
    lines = []
    for method, worlds in BASELINES:
        for name in worlds:
            for seed in (1, 2):
                d = get_method(method).run(load_world(name), seed).to_dict()
                for k in ("train_seconds", "plan_seconds"):
                    d.pop(k, None)
                lines.append(
                    f"{method:<9} {name:<9} seed {seed} {d['status']:<7} {d['steps']:>3} {_sha(d)}"
                )
                print(lines[-1], flush=True)
    return lines


def main() -> int:
    import mep_ros

    print("mep_ros from", mep_ros.__file__.rsplit("/mep_ros/", 1)[0], file=sys.stderr)
    if "--baselines" in sys.argv:
        lines = baselines()
        print("total", hashlib.sha256("\n".join(lines).encode()).hexdigest())
        return 0
    lines = []
    for name, steps in WORLDS:
        for seed in SEEDS:
            lines.append(case(name, steps, seed, "mep_plus", False))
            print(lines[-1], flush=True)
    # the paper's variant and the until-learned stop rule, on one world each
    for variant, ul in (("mep", False), ("mep_plus", True)):
        lines.append(case("mining", 1500, 1, variant, ul))
        print(lines[-1], flush=True)
    print("total", hashlib.sha256("\n".join(lines).encode()).hexdigest())
    return 0


if __name__ == "__main__":
    sys.exit(main())
