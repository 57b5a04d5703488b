"""Exporting the learned model to files: ``domain.pddl`` + ``problem.pddl`` (checked by planning),
or a BT XML tree.

Every check runs before anything is written, and the files are written all-or-nothing
(:func:`~mep_ros.core.safe_files.atomic_write_all`): a bad goal or a goal no plan reaches leaves the
folder as it was.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError
from ..safe_files import atomic_write_all
from ..world import parse_goal
from .bt import goal_skills, tree_xml
from .pddl import PlanningModel, domain_text, problem_text
from .planning import Plan, solve

DOMAIN_FILE = "domain.pddl"
PROBLEM_FILE = "problem.pddl"


@dataclass(frozen=True)
class PddlExport:
    """What :func:`export_pddl` wrote: the two files, the actions left out, and the checking plan
    (if any)."""

    files: tuple[Path, ...]
    actions: int
    left_out: tuple[str, ...]
    plan: Plan | None


def export_pddl(
    model: PlanningModel,
    state: int,
    goal: Mapping[str, int],
    folder: str | os.PathLike[str],
    durative: bool = False,
    check: bool = True,
) -> PddlExport:
    """Write ``folder/domain.pddl`` and ``folder/problem.pddl``; with ``check``, only if Fast
    Downward finds a plan.

    Raises:
        UnknownNameError, ConfigError: an unknown goal feature or a bad value (nothing written).
        PlanningError: no plan reaches the goal under the learned model (nothing written).
        ConfigError: ``check`` without the ``stacks`` extra installed (naming it).
    """
    domain = domain_text(model, goal, durative)
    problem = problem_text(model, state, goal)
    plan = (
        solve(model, state, goal) if check else None
    )  # the classical domain: Fast Downward takes no durations
    folder = Path(folder)
    files = atomic_write_all({folder / DOMAIN_FILE: domain, folder / PROBLEM_FILE: problem})
    left = tuple(model.actions[a] for a in range(len(model.actions)) if not model.usable(a))
    return PddlExport(tuple(files), len(model.actions) - len(left), left, plan)


@dataclass(frozen=True)
class PddlTexts:
    """The PDDL of a running system's learned model: domain and problem text, and the actions left
    out."""

    domain: str
    problem: str
    left_out: tuple[str, ...]


def pddl_texts(
    model: PlanningModel,
    state: int,
    goal_text: str,
    default_goal: Mapping[str, int],
    durative: bool = False,
) -> PddlTexts:
    """Domain and problem text of ``model`` at ``state`` for ``goal_text`` (``''`` =
    ``default_goal``), unchecked.

    Raises ConfigError/UnknownNameError naming the bad goal part.
    """
    goal = parse_goal(goal_text) if goal_text.strip() else dict(default_goal)
    if not goal:
        raise ConfigError(
            "goal: empty, and the world has no test goal; expected feature=0|1[,feature=0|1]"
        )
    left = tuple(model.actions[a] for a in range(len(model.actions)) if not model.usable(a))
    return PddlTexts(domain_text(model, goal, durative), problem_text(model, state, goal), left)


def export_bt(
    features: Sequence[str],
    goal: Mapping[str, int],
    palette: Sequence[str],
    out: str | os.PathLike[str],
    descriptions: Mapping[str, str] | None = None,
    attempts: int = 3,
) -> Path:
    """Write the BehaviorTree.CPP tree of ``goal`` over the learned skills ``palette`` to
    ``out``."""
    text = tree_xml(goal_skills(features, goal), palette, attempts, descriptions)
    return atomic_write_all({out: text})[0]
