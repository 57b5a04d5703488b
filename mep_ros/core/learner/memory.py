"""What the learner remembers of the states it saw: recent states, unexplained (noisy) features,
known effects as bits."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class StateMemory:
    """The reservoir of recently seen states, the features whose latest change no known effect
    explains, and per action the bit masks of its known effect.

    Args:
        effects: per action, its known unit effects ``(feature, value)``.
        n_features: the world's feature count.
        capacity: how many recent states are kept (``MepConfig.state_memory``); the oldest is
        overwritten.
    """

    __slots__ = ("_nbytes", "capacity", "known", "n_features", "noisy", "pos", "recent")

    def __init__(
        self, effects: Sequence[Sequence[tuple[int, int]]], n_features: int, capacity: int
    ) -> None:
        self.n_features = n_features
        self._nbytes = max(1, (n_features + 7) // 8)
        self.capacity = capacity
        #: ring buffer of recently seen states, next written at ``pos`` once full
        self.recent: list[int] = []
        self.pos = 0
        #: features whose latest change no known effect explains (noise, as far as the learner can
        #: tell)
        self.noisy = 0
        #: per action: (mask of its known-effect features, their known values as bits)
        self.known = [
            (sum(1 << f for f, _ in effs), sum(v << f for f, v in effs)) for effs in effects
        ]

    def state_row(self, state: int) -> np.ndarray:
        """A bitset state as a 0/1 ``uint8`` row of length ``n_features``."""
        b = np.frombuffer(int(state).to_bytes(self._nbytes, "little"), dtype=np.uint8)
        return np.unpackbits(b, bitorder="little")[: self.n_features]

    def known_mask(self, a: int) -> int:
        """The features action ``a``'s known effect sets."""
        return self.known[a][0]

    def explained(self, a: int, before: int, after: int) -> int:
        """The features that changed from ``before`` to ``after`` as action ``a``'s known effect
        says."""
        mask, want = self.known[a]
        return (before ^ after) & mask & ~(after ^ want)

    def saw(self, a: int, before: int, after: int) -> None:
        """Remember ``after`` and update the noisy features from one primitive transition."""
        if len(self.recent) < self.capacity:
            self.recent.append(after)
        else:
            self.recent[self.pos] = after
            self.pos = (self.pos + 1) % self.capacity
        changed = before ^ after
        self.noisy = (self.noisy & ~changed) | (changed & ~self.explained(a, before, after))

    def restore(self, recent: list[int], pos: int, noisy: int) -> None:
        """Take the remembered states and noisy features of a loaded library."""
        self.recent[:] = recent
        self.pos = pos
        self.noisy = noisy
