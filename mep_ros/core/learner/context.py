"""One skill execution's running state (:class:`Ctx`) and the callback types around it, shared by the agent,
training and goal pursuit."""

from __future__ import annotations

from collections.abc import Callable

from ..port import WorldPort
from .skills import Arm, Effect

Cancel = Callable[[], bool] | None
#: ``on_step(steps_done, action, top_arm, element, state)`` after every primitive step of an execution
StepCallback = Callable[[int, int, tuple, str, int], None] | None


class Ctx:
    """One execution's running state: the port, the current state, the step budget, cancel, progress callback."""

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

    def __init__(self, port: WorldPort, state: int, limit: int, cancel: Cancel, greedy: bool,
                 on_step: StepCallback = None) -> None:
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
#: ``run_skill(effect, ctx, depth, stack) -> (success, arm run)``: execute a skill hierarchically from ``ctx.state``
RunSkill = Callable[[Effect, Ctx, int, list[Effect]], tuple[bool, Arm | None]]
