"""``mep_plus_fd``: train as ``mep_plus``, plan over the learned model with Fast Downward, execute,
re-plan when broken.

Each run trains exactly as ``mep_plus`` does (same agent seed, same training world seed), so the
two methods' rows are paired. The evaluation episode (same world seed as ``mep_plus``'s) plans
from the observed state with :func:`~mep_ros.core.stacks.planning.solve` and executes the plan
step by step; every transition is reported to the learner (``observe``), and when the observed
state differs from the one the model predicts (noise moved a feature, or a step failed because the
learned condition was wrong there) it re-plans from the observed state over the refitted model
(as the oracle re-plans after noise: a flip may also shorten the way).
A goal the model cannot reach ends the run early (``gave_up``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import MepError, PlanningError
from ..learner.config import MepConfig
from ..learner.method import PLUS_CONFIG, eval_port, trained_for_run
from ..methods import RunResult, Status, register
from ..port import WorldPort
from ..world import World
from .extra import require
from .pddl import PlanningModel, learned_model
from .planning import ENGINES, solve


def plan_and_execute(
    model_now: Callable[[], PlanningModel],
    observe: Callable[[int, int, int], None],
    port: WorldPort,
    goal: Mapping[str, int],
    budget: int,
    engine: str = ENGINES[0],
) -> dict[str, Any]:
    """Reach ``goal`` by planning over the learned model and executing on ``port``, re-planning when
    broken.

    ``model_now()`` is the learned model at this moment, ``observe(before, action, after)`` reports
    each executed transition to the learner (so a wrong condition is refitted before the re-plan).
    Returns ``{success, steps, actions, plans, first_plan_length, planner_seconds, message}``.
    """
    model = model_now()
    lits = model.goal_literals(goal)

    def reached(s: int) -> bool:
        return all(((s >> f) & 1) == v for f, v in lits)

    state = port.observe()
    steps, plans, first, seconds = 0, 0, None, 0.0
    actions: list[str] = []
    message = "step budget spent"
    while not reached(state) and steps < budget:
        t0 = time.perf_counter()
        try:
            plan = solve(model, state, goal, engine)
        except PlanningError as e:
            message = str(e)
            break
        finally:
            seconds += time.perf_counter() - t0
        plans += 1
        if first is None:
            first = len(plan.actions)
        if not plan.actions:
            message = "the planner returned an empty plan for an unmet goal"
            break
        todo = list(plan.actions)
        while todo and not reached(state) and steps < budget:
            a = todo.pop(0)
            predicted = model.apply(a, state)
            after = port.act(a)
            observe(state, a, after)
            actions.append(model.actions[a])
            steps += 1
            state = after
            if state != predicted:
                break  # noise moved a feature or a step failed: re-plan from the observed state
        if not reached(state):
            model = model_now()  # re-plan over the refitted conditions
    if reached(state):
        message = "goal reached"
    return {
        "success": reached(state),
        "steps": steps,
        "actions": actions,
        "plans": plans,
        "first_plan_length": first,
        "planner_seconds": seconds,
        "message": message,
    }


@dataclass
class MepFdPlanner:
    """``run(world, seed) -> RunResult``: mep_plus training, then planning with Fast Downward over
    the learned model."""

    name: str = "mep_plus_fd"
    config: MepConfig = PLUS_CONFIG
    engine: str = ENGINES[0]

    def run(self, world: World, seed: int) -> RunResult:
        require("unified_planning", "up_fast_downward")
        t0 = time.perf_counter()
        try:
            agent, report = trained_for_run(world, self.config, seed)
            t1 = time.perf_counter()
            res = plan_and_execute(
                lambda: learned_model(agent.interface, agent.preconditions),
                agent.observe,
                eval_port(world, seed),
                dict(world.goal),
                world.episode_length,
                self.engine,
            )
            t2 = time.perf_counter()
        except MepError as e:
            return RunResult(
                self.name,
                world.name,
                seed,
                Status.ERROR,
                0,
                message=f"{type(e).__name__}: {e}",
                train_seconds=time.perf_counter() - t0,
            )
        status = (
            Status.SUCCESS
            if res["success"]
            else (Status.FAILURE if res["steps"] >= world.episode_length else Status.GAVE_UP)
        )
        extra = {
            "plans": res["plans"],
            "first_plan_length": res["first_plan_length"],
            "planner_seconds": res["planner_seconds"],
            "engine": self.engine,
            "arms": report.arms,
        }
        return RunResult(
            self.name,
            world.name,
            seed,
            status,
            res["steps"],
            trajectory=res["actions"],
            train_steps=report.steps,
            train_seconds=t1 - t0,
            plan_seconds=t2 - t1,
            message=res["message"],
            extra=extra,
        )


@register("mep_plus_fd")
def _mep_plus_fd() -> MepFdPlanner:
    return MepFdPlanner()
