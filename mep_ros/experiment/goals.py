"""Goals never trained: random conjunctions of 2-3 reachable features, by planning over the learned
model vs composing skills.

Run *r* on a world: an agent trains as ``mep_plus`` does (5,000 steps, the seeds of
:class:`~mep_ros.core.learner.method.MepMethod`), a goal is drawn from the run seed (2 or 3
features set to the value they do not have in the initial state, not the world's test goal, and
reachable: the oracle finds a plan), and three methods pursue it from the initial state on the same
noisy episode seed within the same budget (twice the world's episode length):

- ``plan``: Fast Downward over the learned model, re-planning when broken
  (:func:`~mep_ros.core.stacks.method.plan_and_execute`);
- ``compose``: the goal's skills one unmet literal after another, as ``goal_executor`` composes
  them (:meth:`MepAgent.pursue`);
- ``oracle``: the shortest plan under the true conditions, re-planned after noise.

Each of ``plan`` and ``compose`` gets its own copy of the trained agent (both learn while acting).
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import multiprocessing
import random
from collections.abc import Callable, Sequence
from typing import Any

from ..core.errors import PlanningError
from ..core.learner.agent import MepAgent
from ..core.learner.method import PLUS_CONFIG
from ..core.oracle import OraclePolicy, shortest_plan
from ..core.port import LocalPort
from ..core.seeds import derive_seed, mep_seed
from ..core.stacks.method import plan_and_execute
from ..core.stacks.pddl import learned_model
from ..core.world import World
from .table import wilson_interval
from .worker import load_ref

METHODS = ("plan", "compose", "oracle")


def draw_goal(world: World, rng: random.Random, tries: int = 200) -> dict[str, int]:
    """A reachable conjunction of 2-3 features at the value they do not have initially (not the test
    goal)."""
    test = dict(world.goal)
    for _ in range(tries):
        k = rng.choice((2, 3))
        feats = rng.sample(range(world.n_features), k)
        goal = {world.features[f]: 1 - ((world.initial_state >> f) & 1) for f in feats}
        if goal == test:
            continue
        try:
            shortest_plan(world, goal=goal)
        except PlanningError:
            continue
        return goal
    raise PlanningError(
        f"no reachable 2-3 feature goal found in world {world.name!r} after {tries} draws"
    )


def _episode(world: World, seed: int) -> World:
    env = world.copy()
    env.reset(seed=derive_seed(seed, "goals", "episode"))
    return env


def run_one(ref: str, run: int, base_seed: int = 0, steps: int = 5000) -> list[dict[str, Any]]:
    """The three methods on run ``run`` of world ``ref``: one record per method."""
    world = load_ref(ref)
    seed = derive_seed(base_seed, "goals", world.name, run)
    goal = draw_goal(world, random.Random(seed))
    budget = 2 * world.episode_length
    train = world.copy()
    train.reset(seed=mep_seed(seed, "train"))
    port = LocalPort(train)
    agent = MepAgent(port.interface, PLUS_CONFIG, mep_seed(seed, "agent"))
    agent.train(port, steps)
    mask, want = world.goal_masks(goal)
    base = {
        "world": world.name,
        "run": run,
        "seed": seed,
        "goal": goal,
        "oracle_length": len(shortest_plan(world, goal=goal)),
    }
    out = []
    a1 = copy.deepcopy(agent)
    env = _episode(world, seed)
    res = plan_and_execute(
        lambda: learned_model(a1.interface, a1.preconditions),
        a1.observe,
        LocalPort(env),
        goal,
        budget,
    )
    out.append(
        {
            **base,
            "method": "plan",
            "success": res["success"],
            "steps": res["steps"],
            "plans": res["plans"],
        }
    )
    a2 = copy.deepcopy(agent)
    env = _episode(world, seed)
    res = a2.pursue(goal, LocalPort(env), budget)
    out.append({**base, "method": "compose", "success": res.success, "steps": res.steps})
    env = _episode(world, seed)
    policy = OraclePolicy(world, goal)
    state, n = env.state, 0
    while state & mask != want and n < budget:
        a = policy.act(state)
        if a is None:
            break
        state, _ = env.step(a)
        n += 1
    out.append({**base, "method": "oracle", "success": state & mask == want, "steps": n})
    return out


def run_all(
    refs: Sequence[str],
    runs: int,
    jobs: int = 1,
    base_seed: int = 0,
    on_record: Callable[[dict[str, Any]], None] | None = None,
    first: int = 0,
) -> list[dict[str, Any]]:
    """Runs ``first .. first + runs - 1`` of every world, in ``jobs`` processes; returns the records
    (also passed to ``on_record`` as they come)."""
    tasks = [
        (ref, r) for r in range(first, first + runs) for ref in refs
    ]  # interleaved: a stopped sweep covers every world
    records: list[dict[str, Any]] = []

    def take(recs: list[dict[str, Any]]) -> None:
        for rec in recs:
            records.append(rec)
            if on_record is not None:
                on_record(rec)

    if jobs == 1:
        for ref, r in tasks:
            take(run_one(ref, r, base_seed))
        return records
    with cf.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        for fut in cf.as_completed([pool.submit(run_one, ref, r, base_seed) for ref, r in tasks]):
            take(fut.result())
    return records


def summary(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (world, method): success with its Wilson interval, mean steps of the successes, and the
    ratio of mean steps to the oracle's over the runs both solved."""
    rows = []
    worlds = list(dict.fromkeys(r["world"] for r in records))
    for w in worlds:
        oracle = {r["run"]: r for r in records if r["world"] == w and r["method"] == "oracle"}
        for m in METHODS:
            rs = [r for r in records if r["world"] == w and r["method"] == m]
            k, n = sum(bool(r["success"]) for r in rs), len(rs)
            both = [r for r in rs if r["success"] and oracle.get(r["run"], {}).get("success")]
            ratio = (
                sum(r["steps"] for r in both) / max(1, sum(oracle[r["run"]]["steps"] for r in both))
                if both
                else None
            )
            good = [r["steps"] for r in rs if r["success"]]
            lo, hi = wilson_interval(k, n)
            rows.append(
                {
                    "world": w,
                    "method": m,
                    "successes": k,
                    "runs": n,
                    "success_ci95": [lo, hi],
                    "steps_mean": sum(good) / len(good) if good else None,
                    "steps_vs_oracle": ratio,
                }
            )
    return rows
