"""Plans over the learned model: the PDDL of :mod:`.pddl` solved by Fast Downward through unified-planning.

Needs the optional ``stacks`` extra (``pip install 'mep_ros[stacks]'``); without it every entry
point raises a one-line :class:`~mep_ros.core.errors.ConfigError` naming the extra. The default
engine is ``fast-downward-opt`` (A* with an admissible heuristic: a shortest plan under the
learned model); ``fast-downward`` (LAMA's first iteration) is the faster, satisficing choice.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError, PlanningError
from .pddl import PlanningModel, domain_text, problem_text

EXTRA = "stacks"
#: The unified-planning engines this module may call.
ENGINES = ("fast-downward-opt", "fast-downward")


def require(*modules: str) -> None:
    """Raise a one-line error naming the ``stacks`` extra when one of ``modules`` is not installed."""
    for mod in modules:
        try:
            importlib.import_module(mod)
        except ImportError:
            raise ConfigError(f"this needs the optional package {mod.split('.')[0]!r}: "
                              f"pip install 'mep_ros[{EXTRA}]'") from None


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
    except Exception as e:  # noqa: BLE001 - the reader raises many kinds; one line says which
        raise PlanningError(f"unified-planning cannot read the PDDL: {type(e).__name__}: {str(e)[:200]}") from e


def solve(model: PlanningModel, state: int, goal: Mapping[str, int], engine: str = ENGINES[0],
          timeout: float = 60.0) -> Plan:
    """A plan from ``state`` to ``goal`` under ``model`` (``PlanningError`` when no plan reaches the goal)."""
    if engine not in ENGINES:
        raise ConfigError(f"engine: {engine!r} is not one of {', '.join(ENGINES)}")
    if not timeout > 0:
        raise ConfigError(f"timeout: expected seconds > 0, got {timeout!r}")
    problem = parse(domain_text(model, goal), problem_text(model, state, goal))
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.shortcuts import OneshotPlanner

    with OneshotPlanner(name=engine) as planner:
        result = planner.solve(problem, timeout=timeout)
    if result.status not in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY) or result.plan is None:
        why = {S.UNSOLVABLE_PROVEN: "no plan reaches it under the learned model",
               S.UNSOLVABLE_INCOMPLETELY: "no plan reaches it under the learned model",
               S.TIMEOUT: f"the planner ran out of time ({timeout:g} s)"}.get(result.status, result.status.name)
        goal_text = ",".join(f"{f}={v}" for f, v in goal.items())
        raise PlanningError(f"goal {goal_text}: {why}")
    names = model.names
    idx = tuple(names.action_index(ai.action.name) for ai in result.plan.actions)
    return Plan(idx, tuple(model.actions[a] for a in idx), engine, result.status.name)
