"""When the skill server saves its library: after so many new observations, or so many seconds after
a change."""

from __future__ import annotations

import time


class AutosavePolicy:
    """Counts changes since the last save and says when a save is due.

    Due when ``every`` changes have accumulated (0 = never by count), or when anything changed
    and ``period`` seconds have passed since the last save (0 = never by time).
    """

    def __init__(self, period: float, every: int, clock=time.monotonic) -> None:
        self.period, self.every, self.clock = float(period), int(every), clock
        self.unsaved = 0
        self.dirty = False
        self.last_save = clock()

    def changed(self, n: int = 1) -> None:
        """Record ``n`` changes (observations, steps); ``n = 0`` marks a change with no count."""
        self.unsaved += int(n)
        self.dirty = True

    def due(self) -> bool:
        if self.every and self.unsaved >= self.every:
            return True
        return bool(self.period and self.dirty and self.clock() - self.last_save >= self.period)

    def saved(self) -> None:
        self.unsaved = 0
        self.dirty = False
        self.last_save = self.clock()
