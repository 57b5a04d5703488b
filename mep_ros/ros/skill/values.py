"""What a skill service takes and gives: its static parameters, execution modes, events, step
feedback and the result of an execution. Imports no rclpy."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from mep_ros.core.errors import CommunicationError, MepError
from mep_ros.core.learner import ExecutionResult
from mep_ros.ros.process.paths import allowed_dirs

#: the SkillEvent kinds a learner emits
EVENT_KINDS = ("arm_created", "arm_refined", "arm_retired", "arm_selected", "skill_executed")
#: execution modes (the values of Execute.Request.DEFAULT, GREEDY, EXPLORE)
DEFAULT, GREEDY, EXPLORE = 0, 1, 2
#: the longest skill name quoted in a refusal (mep_msgs_py.values.MAX_TEXT, the longest text a
# message carries)
NAME_SHOWN = 256
#: skill names listed in an unknown-skill refusal (skill_server/list has them all)
NAMES_LISTED = 12

Cancel = Callable[[], bool]


def event_filter(text: str, param: str) -> frozenset[str] | None:
    """The events to publish of a parameter's text ('all' = None, 'none', or a comma list of
    EVENT_KINDS)."""
    text = text.strip()
    if text == "all":
        return None
    if text == "none":
        return frozenset()
    kinds = {e.strip() for e in text.split(",") if e.strip()}
    bad = sorted(kinds - set(EVENT_KINDS))
    if bad:
        raise MepError(
            f"parameter {param}: unknown event {bad[0]!r}; expected 'all', 'none' or a comma list "
            f"of {', '.join(EVENT_KINDS)}"
        )
    return frozenset(kinds)


@dataclass(frozen=True)
class StaticParams:
    """The parameters a skill service reads once (the node's static parameters of the same
    names)."""

    seed: int = 0
    library_path: str = ""
    allowed: Sequence[Path] = field(default_factory=lambda: allowed_dirs(""))
    execute_budget: int = 0
    outage_timeout: float = 60.0
    library_period: float = 2.0
    events: frozenset[str] | None = None
    train_events: frozenset[str] | None = frozenset({"arm_created", "arm_refined", "arm_retired"})
    max_train_steps: int = 10**7


@dataclass(frozen=True)
class StepFeedback:
    """One step of an execution, as its feedback reports it."""

    steps_done: int
    budget: int
    action: str
    element: str
    arm: tuple[str, ...]
    state: int


@dataclass(frozen=True)
class Execution:
    """One execution: the learner's result, its budget and duration, and the error that stopped it
    (if any)."""

    result: ExecutionResult
    budget: int
    seconds: float
    error: CommunicationError | None = None
