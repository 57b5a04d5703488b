"""Plans over the learned model: the PDDL of :mod:`.pddl` solved by Fast Downward through
unified-planning.

Needs the optional ``stacks`` extra (``pip install 'mep_ros[stacks]'``); without it every entry
point raises a one-line :class:`~mep_ros.core.errors.ConfigError` naming the extra. The default
engine is ``fast-downward-opt`` (A* with an admissible heuristic: a shortest plan under the
learned model); ``fast-downward`` (LAMA's first iteration) is the faster, satisficing choice.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import PlanningError
from ..params import check_all, choice, number
from .extra import require
from .pddl import PlanningModel, problem_text

#: The unified-planning engines this module may call.
ENGINES = ("fast-downward-opt", "fast-downward")


def _environment() -> Any:
    require("unified_planning", "up_fast_downward")
    from unified_planning.shortcuts import get_environment

    env = get_environment()
    env.credits_stream = None  # no engine credits on every call
    env.error_used_name = False  # PDDL lets a predicate and an action share a name
    return env


@dataclass(frozen=True)
class Plan:
    """A plan: world action indices, their names, and the engine's status."""

    actions: tuple[int, ...]
    names: tuple[str, ...]
    engine: str
    status: str


def parse(domain: str, problem: str) -> Any:
    """The unified-planning problem of PDDL ``domain`` and ``problem`` text."""
    _environment()
    from unified_planning.io import PDDLReader

    try:
        return PDDLReader().parse_problem_string(domain, problem)
    except Exception as e:
        raise PlanningError(
            f"unified-planning cannot read the PDDL: {type(e).__name__}: {str(e)[:200]}"
        ) from e


def build(model: PlanningModel, state: int, goal: Mapping[str, int]) -> Any:
    """The unified-planning problem of ``model``, ``state`` and ``goal`` built directly, the same
    task the PDDL files of :func:`~mep_ros.core.stacks.pddl.domain_text` and
    :func:`~mep_ros.core.stacks.pddl.problem_text` state (parsing that text costs seconds; building
    it, milliseconds)."""
    _environment()
    from unified_planning.shortcuts import (
        And,
        BoolType,
        Fluent,
        InstantaneousAction,
        Not,
        Object,
        Or,
        Problem,
        UserType,
    )

    lits = model.goal_literals(goal)
    names = model.names
    kind = UserType("object")
    fluent = {
        p: Fluent(p, BoolType(), **{f"x{i}": kind for i in range(n)})
        for p, n in names.arities().items()
    }
    objects = {o: Object(o, kind) for o in names.constants()}
    atoms = [
        fluent[names.predicates[f]](*(objects[o] for o in names.objects(f)))
        for f in range(len(model.features))
    ]

    def lit(f: int, v: int) -> Any:
        return atoms[f] if v else Not(atoms[f])

    problem = Problem(names.domain)
    for fl in fluent.values():
        problem.add_fluent(fl, default_initial_value=False)
    problem.add_objects(objects.values())
    for a in range(len(model.actions)):
        if not model.usable(a):
            continue
        act = InstantaneousAction(names.actions[a])
        c = model.conditions[a]
        if c.form in ("all", "any") and c.literals:
            terms = [lit(f, v) for f, v in c.literals]
            act.add_precondition(Or(*terms) if c.form == "any" and len(terms) > 1 else And(*terms))
        for f, v in model.effects[a]:
            act.add_effect(atoms[f], bool(v))
        problem.add_action(act)
    for f in range(len(model.features)):
        if (state >> f) & 1:
            problem.set_initial_value(atoms[f], True)
    for f, v in lits:
        problem.add_goal(lit(f, v))
    return problem


def _private_sas_file(planner: Any) -> None:
    """Make Fast Downward write its translated task next to the plan file (a fresh temp folder per
    call).

    Its driver writes ``output.sas`` into the working directory by default, so two planners started
    in one folder (parallel experiment jobs, a test next to an experiment) read each other's tasks.
    """
    base = getattr(planner, "_base_cmd", None)
    if base is None:  # pragma: no cover - another engine layout: it keeps its own defaults
        return

    def cmd(plan_filename: str) -> list[str]:
        return [
            *base(plan_filename),
            "--sas-file",
            os.path.join(os.path.dirname(plan_filename), "output.sas"),
        ]

    planner._base_cmd = cmd


#: The options of :func:`solve`.
SOLVE_OPTIONS = {
    "engine": choice(ENGINES[0], ENGINES, "unified-planning engine"),
    "timeout": number(60.0, "seconds the planner may take", min=0.0, min_open=True),
}


def solve(
    model: PlanningModel,
    state: int,
    goal: Mapping[str, int],
    engine: str = SOLVE_OPTIONS["engine"].default,
    timeout: float = SOLVE_OPTIONS["timeout"].default,
) -> Plan:
    """A plan from ``state`` to ``goal`` under ``model`` (``PlanningError`` when no plan reaches the
    goal)."""
    check_all("solve", SOLVE_OPTIONS, {"engine": engine, "timeout": timeout})
    problem_text(
        model, state, goal
    )  # the same checks of the state and goal as the exported files get
    problem = build(model, state, goal)
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.shortcuts import OneshotPlanner

    with OneshotPlanner(name=engine) as planner:
        _private_sas_file(planner)
        result = planner.solve(problem, timeout=timeout)
    if result.status not in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY) or result.plan is None:
        why = {
            S.UNSOLVABLE_PROVEN: "no plan reaches it under the learned model",
            S.UNSOLVABLE_INCOMPLETELY: "no plan reaches it under the learned model",
            S.TIMEOUT: f"the planner ran out of time ({timeout:g} s)",
        }.get(result.status, result.status.name)
        goal_text = ",".join(f"{f}={v}" for f, v in goal.items())
        raise PlanningError(f"goal {goal_text}: {why}")
    names = model.names
    idx = tuple(names.action_index(ai.action.name) for ai in result.plan.actions)
    return Plan(idx, tuple(model.actions[a] for a in idx), engine, result.status.name)
