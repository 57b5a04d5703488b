"""A validated robot as plain data: its features, actions (call, known effect, safety guard), reset
and budgets.

:mod:`.robot_file` builds a :class:`RobotSpec` from a robot file; the bridge resolves it against the
installed interfaces (:mod:`mep_ros.ros.robot.resolve`) and runs it (:mod:`mep_ros.ros.robot.link`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .conditions import Condition, Dnf, dnf_holds
from .port import WorldInterface


@dataclass(frozen=True)
class Predicate:
    """A test that turns one message field's value into a boolean feature value."""

    op: str  #: truthy, falsy, ==, !=, >, >=, <, <=, in, between
    arg: Any = None

    def __call__(self, value: Any) -> bool:
        op, arg = self.op, self.arg
        if op == "truthy":
            return bool(value)
        if op == "falsy":
            return not bool(value)
        if op == "==":
            return value == arg
        if op == "!=":
            return value != arg
        if op == "in":
            return value in arg
        x = float(value)
        if op == "between":
            return arg[0] <= x <= arg[1]
        return {">": x > arg, ">=": x >= arg, "<": x < arg, "<=": x <= arg}[op]

    def __str__(self) -> str:
        if self.arg is None:
            return self.op
        arg = list(self.arg) if isinstance(self.arg, tuple) else self.arg
        return f"{self.op} {arg!r}"


@dataclass(frozen=True)
class FeatureSpec:
    """A boolean feature read from a topic."""

    name: str
    topic: str
    type: str
    field: tuple[tuple[str, tuple[int, ...]], ...]  #: path parts: (attribute, indices)
    field_text: str
    predicate: Predicate
    stale_after: float
    #: subscribe reliable + transient-local (else best-effort, which matches any publisher)
    latched: bool = False


@dataclass(frozen=True)
class CallSpec:
    """A call of an existing service or action with constant request/goal fields."""

    kind: str  #: "service" or "action"
    name: str  #: the ROS service or action name
    type: str
    request: Mapping[str, Any]
    timeout: float
    settle: float
    success_field: str = ""
    success_path: tuple[tuple[str, tuple[int, ...]], ...] = ()


@dataclass(frozen=True)
class ActionSpec:
    """A primitive action of the robot: the call, its known effect and its safety guard."""

    name: str
    call: CallSpec
    effects: tuple[tuple[int, int], ...]  #: (feature index, 0|1)
    allowed: Condition | None
    allowed_dnf: Dnf | None
    allowed_text: str = ""

    def guard_holds(self, state: int) -> bool:
        """Whether the safety guard lets the action run in ``state`` (no guard: always)."""
        return self.allowed_dnf is None or dnf_holds(self.allowed_dnf, state)

    def effect_holds(self, state: int) -> bool:
        """Whether the known effect shows in ``state``."""
        return all(((state >> f) & 1) == v for f, v in self.effects)


@dataclass(frozen=True)
class ResetSpec:
    """How the robot gets back to its start state: a call, a list of actions, or nothing."""

    call: CallSpec | None = None
    actions: tuple[int, ...] = ()

    @property
    def none(self) -> bool:
        return self.call is None and not self.actions


@dataclass(frozen=True)
class Training:
    """Budgets of a robot run: primitive steps and/or wall minutes, evaluation episodes."""

    steps: int = 1000
    minutes: float = 0.0  #: 0 = no time budget
    episodes: int = 10
    seed: int = 0
    variant: str = ""  #: the skill server's learner variant for this robot ('' = its default)
    until_learned: bool = (
        False  #: stop training once learned (MepConfig.until_learned); ``steps`` is then the cap
    )


@dataclass(frozen=True)
class RobotSpec:
    """A validated robot file."""

    name: str
    source: str
    features: tuple[FeatureSpec, ...]
    actions: tuple[ActionSpec, ...]
    reset: ResetSpec
    episode_length: int
    goal: tuple[tuple[str, int], ...]
    curriculum: tuple[tuple[tuple[str, int], ...], ...] = ()
    training: Training = field(default_factory=Training)
    description: str = ""
    start: tuple[str, ...] = ()  #: the command that starts the robot (empty: it is already running)

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)

    def interface(self) -> WorldInterface:
        """The world interface the learner sees: names and known effects (the robot decides the
        rest)."""
        return WorldInterface(
            self.name,
            self.feature_names,
            tuple(a.name for a in self.actions),
            tuple(a.effects for a in self.actions),
            self.episode_length,
            self.goal,
            self.curriculum,
        )

    def topics(self) -> list[tuple[str, str]]:
        """``(topic, type)`` of every feature topic, each once."""
        return list(dict.fromkeys((f.topic, f.type) for f in self.features))

    def calls(self) -> list[CallSpec]:
        """Every service or action the bridge calls (actions and reset), each name once."""
        out: dict[tuple[str, str], CallSpec] = {}
        for a in self.actions:
            out.setdefault((a.call.kind, a.call.name), a.call)
        if self.reset.call is not None:
            out.setdefault((self.reset.call.kind, self.reset.call.name), self.reset.call)
        return list(out.values())


__all__ = [
    "ActionSpec",
    "CallSpec",
    "FeatureSpec",
    "Predicate",
    "ResetSpec",
    "RobotSpec",
    "Training",
]
