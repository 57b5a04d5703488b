"""PDDL problems as worlds: read a domain and a problem, ground them, and get a world file or a
World.

Where to look: :mod:`.reader` parses the files (what is read and what is refused), :mod:`.grounding`
turns a problem into a world file's mapping. :func:`import_world` is the one entry point
(``mep worlds import`` and ``mep experiment --worlds pddl:...`` use it). docs/pddl.md.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .grounding import ACTION_PREDICATES, EPISODE_FACTOR, ground_problem
from .reader import PddlError, read_domain, read_problem

__all__ = [
    "ACTION_PREDICATES",
    "EPISODE_FACTOR",
    "PddlError",
    "import_world",
    "load_pddl_world",
    "pddl_problems",
]


def import_world(
    domain: str | Path,
    problem: str | Path,
    *,
    noise: dict[str, Any] | None = None,
    episode_factor: float = EPISODE_FACTOR,
    action_predicates: str = "auto",
    name: str | None = None,
    max_expansions: int | None = None,
) -> dict[str, Any]:
    """The world file (a mapping, ready for ``yaml.safe_dump``) of a PDDL problem.

    Raises:
        PddlError: one line naming the file and what cannot be read or held by a world.
    """
    return ground_problem(
        read_domain(domain),
        read_problem(problem),
        noise=noise,
        episode_factor=episode_factor,
        action_predicates=action_predicates,
        name=name or _default_name(domain, problem),
        max_expansions=max_expansions,
    )


def _default_name(domain: str | Path, problem: str | Path) -> str:
    """``<domain file stem>_<problem file stem>`` as a world name (problems of a folder often share
    a name)."""
    from .grounding import _names

    return _names([(Path(domain).stem, Path(problem).stem)])[0]


def load_pddl_world(domain: str | Path, problem: str | Path, **kwargs: Any):
    """The :class:`~mep_ros.core.world.World` of a PDDL problem (see :func:`import_world`)."""
    from ..world_file import world_from_dict

    return world_from_dict(import_world(domain, problem, **kwargs), f"{problem}")


def pddl_problems(folder: str | Path) -> list[Path]:
    """The ``.pddl`` problem files of a folder, in natural order (problem2 before problem10)."""
    import re

    p = Path(folder)
    if not p.is_dir():
        raise PddlError(f"{p}: not a folder of problem files")
    files = [f for f in p.iterdir() if f.suffix == ".pddl" and f.is_file()]
    if not files:
        raise PddlError(f"{p}: no .pddl problem files")
    return sorted(
        files, key=lambda f: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", f.name)]
    )
