"""One skill execution's running state (:class:`Ctx`), the callback types around it, and the
learner's parts the loops use (:class:`LearnerParts`), shared by the agent, training and goal
pursuit."""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..port import WorldInterface, WorldPort
from .skills import Arm, Effect, Skill

if TYPE_CHECKING:
    from ..model_plan import ActionModel
    from .arms import ArmBook
    from .config import MepConfig
    from .preconditions import Preconditions

Cancel = Callable[[], bool] | None
#: ``on_step(steps_done, action, top_arm, element, state)`` after every primitive step of an
#: execution
StepCallback = Callable[[int, int, tuple, str, int], None] | None


class Ctx:
    """One execution's running state: the port, the current state, the step budget, cancel, progress
    callback."""

    __slots__ = (
        "cancel",
        "cancelled",
        "greedy",
        "limit",
        "on_step",
        "port",
        "prefer",
        "state",
        "steps",
        "top_arm",
        "top_element",
    )

    def __init__(
        self,
        port: WorldPort,
        state: int,
        limit: int,
        cancel: Cancel,
        greedy: bool,
        on_step: StepCallback = None,
    ) -> None:
        self.port = port
        self.state = state
        self.steps = 0
        self.limit = limit
        self.cancel = cancel
        self.cancelled = False
        self.greedy = greedy
        self.on_step = on_step
        self.top_arm: tuple[str, ...] = ()
        self.top_element = ""
        #: the primitive a goal plan meant the top-level skill to run (``None``: the skill chooses)
        self.prefer: int | None = None

    def stopped(self) -> bool:
        if self.steps >= self.limit:
            return True
        if self.cancel is not None and not self.cancelled and self.cancel():
            self.cancelled = True
        return self.cancelled


#: ``act(ctx, action)``: take a primitive through ``ctx``'s port and learn from the transition
Act = Callable[[Ctx, int], None]
#: ``run_skill(effect, ctx, depth, stack) -> (success, arm run)``: execute a skill hierarchically
#: from ``ctx.state``
RunSkill = Callable[[Effect, Ctx, int, list[Effect]], tuple[bool, Arm | None]]


@dataclass(frozen=True)
class LearnerParts:
    """What the training loop and goal pursuit use of a learner, by name (never the agent
    itself)."""

    #: the learner's settings
    config: MepConfig
    #: names and known effects of the world
    interface: WorldInterface
    #: the learner's one random generator
    rng: random.Random
    #: effect -> its skill
    skills: dict[Effect, Skill]
    #: the skill of an effect, created (without arms) if missing
    skill: Callable[[Effect], Skill]
    #: the learned preconditions
    conditions: Preconditions
    #: effect -> the actions whose known effect sets it
    producers: Mapping[Effect, Sequence[int]]
    #: per action, its known effect as bit masks (:attr:`.memory.StateMemory.known`)
    known: Sequence[tuple[int, int]]
    #: trace mining and each skill's arms (the top-level trace's windows)
    arms: ArmBook
    #: take a primitive through a context and learn from it
    act: Act
    #: execute a skill hierarchically
    run_skill: RunSkill
    #: the learned model a goal is planned over (``model(support)``: over the actions that worked
    #: that often, default ``plan_support``; ``None``: goal order)
    model: Callable[..., ActionModel | None]
