"""Callbacks the training loop calls: progress reports, autosave, anything that watches training.

As stable-baselines3's callbacks: a :class:`TrainCallback` is called when training starts, every
:data:`EVERY` steps while it runs, and once at the end with the report; :class:`CallbackList`
calls several in order. The loop calls them between two decisions, so a callback may read the
learner (e.g. serialise the library) but never drives it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .results import TrainReport

#: Training steps between two ``on_step`` calls.
EVERY = 100


class TrainCallback:
    """Called by the training loop; override the hooks wanted (each does nothing by default)."""

    def on_start(self, budget: int) -> None:
        """Training starts with ``budget`` steps at most."""

    def on_step(self, done: int, budget: int) -> None:
        """``done`` of ``budget`` steps are taken (every :data:`EVERY` steps, and at the end)."""

    def on_end(self, report: TrainReport) -> None:
        """Training ended (after the last ``on_step``)."""


class CallbackList(TrainCallback):
    """Several callbacks, called in order."""

    def __init__(self, callbacks: Iterable[TrainCallback]) -> None:
        self.callbacks = list(callbacks)

    def on_start(self, budget: int) -> None:
        for cb in self.callbacks:
            cb.on_start(budget)

    def on_step(self, done: int, budget: int) -> None:
        for cb in self.callbacks:
            cb.on_step(done, budget)

    def on_end(self, report: TrainReport) -> None:
        for cb in self.callbacks:
            cb.on_end(report)


class ProgressCallback(TrainCallback):
    """``fn(done, budget)`` at every ``on_step`` (a progress bar, feedback)."""

    def __init__(self, fn: Callable[[int, int], None]) -> None:
        self.fn = fn

    def on_step(self, done: int, budget: int) -> None:
        self.fn(done, budget)


#: what ``train(callback=...)`` takes: a callback, a list of them, ``fn(done, budget)``, or ``None``
Callbacks = TrainCallback | Sequence[TrainCallback] | Callable[[int, int], None] | None


def as_callback(callback: Callbacks) -> TrainCallback:
    """One callback from ``None``, a callback, a sequence of them or a progress function."""
    if callback is None:
        return TrainCallback()
    if isinstance(callback, TrainCallback):
        return callback
    if callable(callback):
        return ProgressCallback(callback)
    return CallbackList(as_callback(c) for c in callback)
