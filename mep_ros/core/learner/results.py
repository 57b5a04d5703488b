"""What the learner's calls return: typed results of execute, train, pursue and propose.

Each is built once, where the call ends, with every field it has; ``to_dict`` gives the JSON-able
form (the keys replies and files have always carried).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass
class ExecutionResult:
    """The outcome of one top-level skill execution."""

    skill: str
    success: bool
    steps: int
    start_state: int
    end_state: int
    arm: list[str] = field(default_factory=list)
    message: str = ""
    cancelled: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class TrainReport:
    """The outcome of one training run.

    ``stop`` says why it ended: ``budget`` (all of ``budget`` steps taken), ``learned`` (the
    until-learned rule, :mod:`.stopping`), ``time`` (``max_seconds`` spent) or ``cancelled``.
    """

    #: primitive steps taken
    steps: int
    #: wall seconds
    seconds: float
    #: arms and skills of the library at the end
    arms: int
    skills: int
    cancelled: bool
    #: training episodes (the world is reset every ``train_episode_length`` steps)
    episodes: int
    stop: str
    #: the step budget asked for (with ``until_learned``: the cap)
    budget: int
    until_learned: bool
    #: times a lost world link stopped the run and it resumed (the skill server's port)
    interruptions: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class PursuitResult:
    """The outcome of pursuing a goal (:meth:`MepAgent.pursue`)."""

    success: bool
    steps: int
    #: skill names called, in order
    skills: list[str]
    #: primitive action names taken, in order
    actions: list[str]
    cancelled: bool
    message: str
    end_state: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class Proposal:
    """What ``execute(skill)`` would run first at ``state`` and why (:meth:`MepAgent.propose`).

    ``reason`` is one of ``ucb``, ``greedy``, ``direct``, ``repair``, ``holds`` (or why no arm
    runs); ``probability`` is P(success | state) of ``arm``; ``scores`` has one row per arm:
    ``{"arm", "p", "ucb", "n_s", "n_t"}``.
    """

    skill: str
    state: int
    holds: bool
    scores: list[dict[str, Any]]
    arm: list[str]
    reason: str
    probability: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
