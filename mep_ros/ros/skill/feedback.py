"""Per-step feedback of an execution at a bounded rate: at most one message every ``period`` s,
the last step always sent."""

from __future__ import annotations

import time
from typing import Any, Callable, Sequence

from .values import StepFeedback


class FeedbackThrottle:
    """Pass step feedback to ``send`` at most every ``period`` s, counted from the throttle's
    creation (the goal's start); :meth:`flush` sends the last one held back.

    So an execution shorter than ``period`` gets one feedback, its last step's, and a robot whose
    steps take longer than ``period`` gets every step's. Sending the first step's at once would
    double the client's wake-ups on fast executions (``scripts/bench_ros.py``: 60 vs 30 feedbacks
    for 30 executions).

    A step's message is built only when it is sent (``offer`` takes a factory), so a held-back step
    costs no message. ``period`` 0 sends every step. ``send`` None: nothing is sent (a service
    call).
    """

    def __init__(
        self,
        period: float,
        send: Callable[[Any], None] | None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.period, self.send, self.clock = float(period), send, clock
        self.last = clock()
        self.pending: Callable[[], Any] | None = None
        self.sent = 0

    def offer(self, make: Callable[[], Any]) -> None:
        """A step happened: send its feedback now if the period has passed, else hold it."""
        if self.send is None:
            return
        now = self.clock()
        if now - self.last >= self.period:
            self.pending = None
            self.last = now
            self.sent += 1
            self.send(make())
        else:
            self.pending = make

    def flush(self) -> None:
        """Send the feedback held back (the last step's), if any."""
        if self.pending is not None and self.send is not None:
            make, self.pending = self.pending, None
            self.last = self.clock()
            self.sent += 1
            self.send(make())


class ExecutionSteps:
    """An execution's ``on_step`` callback: what ran so far (``done`` steps, the ``arm``) and each
    step's :class:`~mep_ros.ros.skill.values.StepFeedback` offered to ``throttle``."""

    def __init__(self, budget: int, actions: Sequence[str], throttle: FeedbackThrottle) -> None:
        self.budget, self.actions, self.throttle = budget, actions, throttle
        self.done = 0
        self.arm: list[str] = []

    def __call__(
        self, done: int, action: int, arm: Sequence[str], element: str, state: int
    ) -> None:
        names = tuple(arm)
        self.done, self.arm = done, list(names)
        name = self.actions[action]
        self.throttle.offer(lambda: StepFeedback(done, self.budget, name, element, names, state))
