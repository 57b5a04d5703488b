"""When training stops: the "until learned" rule (the learned model stopped changing) and the time
budget.

:class:`LearnedWatch` is fed, every :data:`CHECK_EVERY` training steps, the learner's own evidence:
the learned condition of every primitive action (form and literals) and whether each goal effect
(when the world names one) has a producing action whose condition is known. The model counts as
learned when no condition changed for ``stable_steps`` steps and every goal effect is covered;
the caller's step budget stays the hard cap. See ``docs/learner.md`` for what it measured.
:class:`TimeBudget` stops training once its wall seconds are spent (a robot file's ``minutes``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Sequence

from ..errors import ConfigError

#: Training steps between two looks at the evidence.
CHECK_EVERY = 25
#: Why a training run ended.
STOP_REASONS = ("budget", "learned", "time", "cancelled")


def parse_budget(value: str | int, name: str = "steps") -> tuple[int | None, bool]:
    """A training budget as given on a command line: ``N`` -> (N, False); ``auto`` -> (None, True)
    (until learned, the default cap); ``auto:CAP`` -> (CAP, True). Raises :class:`ConfigError`
    naming ``name``."""
    if isinstance(value, int) and not isinstance(value, bool):
        if value < 0:
            raise ConfigError(
                f"{name}: expected an integer >= 0, 'auto' or 'auto:CAP', got {value!r}"
            )
        return value, False
    v = str(value).strip()
    if v == "auto":
        return None, True
    auto = v.startswith("auto:")
    try:
        n = int(v[5:] if auto else v)
    except ValueError:
        n = -1
    if n < (1 if auto else 0):
        raise ConfigError(
            f"{name}: expected an integer >= 0, 'auto' or 'auto:CAP' (CAP >= 1), got {value!r}"
        )
    return n, auto


class LearnedWatch:
    """Tracks when the learned conditions last changed (see module docstring).

    Args:
        stable_steps: steps without a change after which the model counts as learned.
    """

    def __init__(self, stable_steps: int) -> None:
        self.stable_steps = int(stable_steps)
        self._keys: tuple | None = None
        self.changed_at = 0
        self._next = 0

    def due(self, step: int) -> bool:
        """Whether ``step`` is a step to look at the evidence."""
        return step >= self._next

    def learned(self, step: int, conditions: Sequence[Hashable], goal_covered: bool) -> bool:
        """Record the evidence at ``step``; ``True`` once nothing changed for ``stable_steps`` and
        the goal is covered."""
        self._next = step + CHECK_EVERY
        keys = tuple(conditions)
        if keys != self._keys:
            self._keys = keys
            self.changed_at = step
            return False
        return goal_covered and step - self.changed_at >= self.stable_steps


class TimeBudget:
    """Training's wall-time budget: :meth:`spent` once ``seconds`` have passed since it was made.

    Args:
        seconds: the budget; ``None`` or 0: no time budget (never spent).
        clock: seconds as a float (``time.monotonic``).
    """

    def __init__(self, seconds: float | None, clock: Callable[[], float] = time.monotonic) -> None:
        bad = isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not seconds >= 0
        if seconds is not None and bad:
            raise ConfigError(f"max_seconds: expected a number >= 0 or None, got {seconds!r}")
        self.clock = clock
        self.end = clock() + float(seconds) if seconds else None

    def spent(self) -> bool:
        """Whether the budget is spent."""
        return self.end is not None and self.clock() >= self.end
