"""What a :class:`~mep_ros.ros.skill.service.SkillService` is handed, once and fully built, and the
defaults.

The service's outputs (:class:`Outputs`: events, library snapshots, progress), its log
(:class:`Log`), the parameters it reads at each use (:class:`DynamicParams`) and the intake of the
steps others caused (:class:`Intake`). The skill server node hands it the ROS ones
(:mod:`mep_ros.ros.skill.topics`, :class:`~mep_ros.ros.process.runtime.RateLimitedLog`,
:class:`~mep_ros.ros.skill.params.LiveParams`, :class:`~mep_ros.ros.world.intake.TransitionIntake`);
in process the defaults here stand in. Imports no rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Protocol, Sequence


class Outputs(Protocol):
    """Where a skill service's events, snapshots and progress go (the node: its topics)."""

    def event(self, ev: Mapping[str, Any], features: Sequence[str]) -> None:
        """A learner event (``features``: the world's, to name the state's true ones)."""
        ...

    def library(self, snapshot: Mapping[str, Any], observations: int) -> None:
        """The learner's snapshot (``observations``: steps of others learned so far)."""
        ...

    def feedback(self, kind: str, done: int, total: int, message: str) -> None:
        """Progress of a request: ``kind`` 'execute' or 'train', ``done`` of ``total`` steps."""
        ...


class Log(Protocol):
    """A skill service's warnings: ``warning`` each time, ``warn`` at a bounded rate."""

    def warning(self, text: str) -> None: ...

    def warn(self, text: str) -> None: ...


class DynamicParams(Protocol):
    """The parameters a skill service reads at each use (they may change while it runs)."""

    def train_steps(self) -> int:
        """Steps of a train request that asks for 0."""
        ...

    def feedback_period(self) -> float:
        """Seconds between two step feedbacks of an execution."""
        ...

    def train_seconds(self) -> float:
        """The wall-time budget of a train request (0: none)."""
        ...


class Intake(Protocol):
    """The steps others caused in the world (and its peers), learned between requests."""

    learned: int

    def attach(self, interface: Any, port: Any) -> None:
        """Learn for the world behind ``port`` from now on."""
        ...

    def learn(self, agent: Any, limit: int) -> int:
        """Teach ``agent`` up to ``limit`` waiting steps; how many."""
        ...


class NoOutputs:
    """Outputs that go nowhere (in process)."""

    def event(self, ev: Mapping[str, Any], features: Sequence[str]) -> None:
        return None

    def library(self, snapshot: Mapping[str, Any], observations: int) -> None:
        return None

    def feedback(self, kind: str, done: int, total: int, message: str) -> None:
        return None


class QuietLog:
    """A log that says nothing (in process)."""

    def warning(self, text: str) -> None:
        return None

    def warn(self, text: str) -> None:
        return None


@dataclass(frozen=True)
class FixedParams:
    """Dynamic parameters that do not change (in process)."""

    steps: int
    period: float = 0.0
    seconds: float = 0.0

    def train_steps(self) -> int:
        return self.steps

    def feedback_period(self) -> float:
        return self.period

    def train_seconds(self) -> float:
        return self.seconds
