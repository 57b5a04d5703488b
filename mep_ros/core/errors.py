"""The one exception tree of mep_ros.

Every error the package raises on purpose is a :class:`MepError`. Callers that
want to turn failures into a message (the CLI, the ROS nodes) catch ``MepError``
and show ``str(err)``; anything else is a bug.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

#: Longest foreign text quoted in an error.
CLIP = 60


def clip(v: Any, n: int = CLIP) -> str:
    """A short, safe rendering of a foreign value for an error message (bounded, whatever was
    given)."""
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 190:
        return f"an integer of {v.bit_length()} bits"
    if isinstance(v, (list, tuple)):
        return f"a list of {len(v)} item(s)"
    if isinstance(v, Mapping):
        return f"an object of {len(v)} field(s)"
    r = repr(v) if isinstance(v, (str, int, float, bool)) or v is None else f"a {type(v).__name__}"
    return r if len(r) <= n else r[: n - 3] + "..."


class MepError(Exception):
    """Base class of every error mep_ros raises deliberately."""


class WorldFileError(MepError):
    """A world file is malformed: bad YAML, a missing field, an unknown name, a bad value."""


class ConditionSyntaxError(WorldFileError):
    """A condition or effect expression does not parse."""


class UnknownNameError(MepError, KeyError):
    """A world, feature, action, skill or method name that does not exist."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class ConfigError(MepError, ValueError):
    """A configuration value is out of range or of the wrong type."""


class PlanningError(MepError):
    """A planner could not produce a plan (unreachable goal, exhausted budget)."""


class SearchBudgetError(PlanningError):
    """A planner's search ran out of its budget before it found a plan or proved there is none."""


class LibraryError(MepError):
    """A skill library file is unreadable, of another version, or made for another world."""


class PathError(MepError):
    """A file path is refused (a symlink met, not a regular file, a recording's file, too big) or
    the OS refused it."""


class BagError(MepError):
    """A bag directory or MCAP file is missing, unreadable or truncated beyond recovery."""


class BusyError(MepError):
    """A request arrived while another one runs (raised by
    :class:`~mep_ros.ros.skill.service.SkillService`)."""


class CancelledError(MepError):
    """A running execution was cancelled on request."""


class CommunicationError(MepError):
    """A ROS peer did not answer in time or went away."""
