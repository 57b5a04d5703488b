"""A skill server's training: the learner's own loop, resumed when the world stops answering for a
while.

:func:`train_through_outages` runs ``agent.train`` and, when a step fails because the world does not
answer (a cut link), reports it, waits up to ``outage_timeout`` s for the world to answer again and
trains the remaining steps from the world's current state. A step whose request reached the world
but whose reply was lost comes back from the world's record and is learned from there, once. Imports
no rclpy.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

from mep_ros.core.errors import CommunicationError
from mep_ros.core.learner import MepAgent, TrainCallback, TrainReport
from mep_ros.core.port import LivePort

from .autosave import AutosavePolicy
from .collaborators import Log, Outputs

Cancel = Callable[[], bool]


class _Overall(TrainCallback):
    """The whole training's progress across its resumptions: ``done`` counts the parts before."""

    def __init__(self, inner: TrainCallback, steps: int) -> None:
        self.inner, self.steps, self.before = inner, steps, 0

    def on_step(self, done: int, budget: int) -> None:
        self.inner.on_step(self.before + done, self.steps)


class Outage:
    """How a training waits for a world that stopped answering: ``timeout`` s, told to ``log`` and
    ``outputs``."""

    def __init__(
        self, timeout: float, clock: Callable[[], float], log: Log, outputs: Outputs
    ) -> None:
        self.timeout, self.clock, self.log, self.outputs = float(timeout), clock, log, outputs

    def wait(self, port: LivePort, cancel: Cancel) -> bool:
        """Whether the world answers within ``timeout`` s (False on cancel or time-out)."""
        end = self.clock() + self.timeout
        while self.clock() < end and not cancel():
            try:
                port.refresh()
                return True
            except CommunicationError:
                continue  # each try waits as long as the port's own timeout
        return False


def train_through_outages(
    agent: MepAgent,
    port: LivePort,
    steps: int,
    callback: TrainCallback,
    cancel: Cancel,
    until_learned: bool,
    outage: Outage,
    max_seconds: float = 0.0,
) -> TrainReport:
    """``agent.train`` for ``steps`` steps (and ``max_seconds`` in all, 0 = no time budget), resumed
    after an outage the world recovers from within ``outage.timeout``; the learner's report with
    ``steps`` (of every part), ``seconds``, ``interruptions`` and ``budget`` (``steps``).
    ``callback`` sees the whole training's steps."""
    total = {"steps": 0, "interruptions": 0}
    t0 = outage.clock()
    overall = _Overall(callback, steps)
    while True:
        start = port.steps
        try:
            r = agent.train(
                port,
                steps - total["steps"],
                callback=overall,
                cancel=cancel,
                until_learned=until_learned,
                max_seconds=_left(max_seconds, outage.clock() - t0),
            )
        except CommunicationError as e:
            total["steps"] += port.steps - start
            overall.before = total["steps"]
            total["interruptions"] += 1
            msg = f"training step failed: {e}; waiting up to {outage.timeout:.0f} s for the world"
            outage.log.warning(msg)
            outage.outputs.feedback("train", total["steps"], steps, msg)
            if not outage.wait(port, cancel):
                raise
            left = steps - total["steps"]
            outage.outputs.feedback(
                "train",
                total["steps"],
                steps,
                f"the world answers again: training resumes ({left} steps left)",
            )
            continue
        return dataclasses.replace(
            r,
            steps=r.steps + total["steps"],
            seconds=outage.clock() - t0,
            interruptions=total["interruptions"],
            budget=steps,
        )


def _left(budget: float, spent: float) -> float | None:
    """What is left of a time budget of ``budget`` s after ``spent`` (None: no budget; a spent one
    stops the next part at once)."""
    if not budget:
        return None
    return max(budget - spent, 1e-9)


class TrainingSaves(TrainCallback):
    """A training's callback that publishes the snapshot (``publish(force)``, at its own rate) and
    saves the library when due (``save_if_due()``), counting the steps as changes in ``autosave``;
    :meth:`done` counts the last ones and publishes the final snapshot."""

    def __init__(
        self,
        autosave: AutosavePolicy,
        publish: Callable[[bool], None],
        save_if_due: Callable[[], None],
    ) -> None:
        self.autosave, self.publish, self.save_if_due = autosave, publish, save_if_due
        self.saved_at = 0

    def on_step(self, done: int, _budget: int) -> None:
        self.publish(False)
        self.autosave.changed(done - self.saved_at)
        self.saved_at = done
        self.save_if_due()

    def done(self, steps: int) -> None:
        self.autosave.changed(steps - self.saved_at)
        self.publish(True)
