"""Every action's learned condition and evidence as numpy arrays: verdicts over thousands of actions at once.

:class:`ConditionTable` mirrors, per primitive action, what :class:`~.preconditions.ActionEvidence`
holds: the cached fit (its best condition and the far edge of its version space, as bit masks of
the features that must be on and off, split into 64-bit words) and the live evidence (whether the
action worked, the features on at some failure, whether its fit is due for a refit). The evidence
writes to it when it records a sample or refits, so the table is always the same as the
evidence; questions asked of many actions at one state (does the condition hold, is the outcome
open, how many features are new to it) are then a few array operations instead of a loop over
the actions (:mod:`.goal_tests`, :func:`.exploration.choose_primitive`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: form codes of :attr:`ConditionTable.form` (the order of :data:`.preconditions.FORMS`)
ALL, ANY, NONE, UNKNOWN = 0, 1, 2, 3
_CODE = {"all": ALL, "any": ANY, "none": NONE, "unknown": UNKNOWN}


def as_words(x: int, words: int) -> np.ndarray:
    """A non-negative bitset as ``words`` little-endian 64-bit words."""
    return np.frombuffer(int(x).to_bytes(8 * words, "little"), dtype="<u8")


class ConditionTable:
    """Per action, its cached fit and live evidence as arrays (see module docstring).

    Args:
        effects: per action, its known unit effects ``(feature, value)``.
        n_features: the world's feature count.
    """

    def __init__(self, effects: Sequence[Sequence[tuple[int, int]]], n_features: int) -> None:
        n = len(effects)
        w = self.words = max(1, (n_features + 63) // 64)
        self.n_features = n_features
        #: the best fit: form code, successes > 0, literals that must be on / off (bit masks as words)
        self.form = np.full(n, UNKNOWN, dtype=np.int8)
        self.succ = np.zeros(n, dtype=bool)
        self.on = np.zeros((n, w), dtype=np.uint64)
        self.off = np.zeros((n, w), dtype=np.uint64)
        #: the far edge of the best fit's version space, the same way
        self.bform = np.full(n, UNKNOWN, dtype=np.int8)
        self.bon = np.zeros((n, w), dtype=np.uint64)
        self.boff = np.zeros((n, w), dtype=np.uint64)
        #: per action, the features of the best fit's positive literals in their order (an AND or OR only), -1 after
        self.pos = np.full((n, 1), -1, dtype=np.int32)
        #: live evidence: the action worked (a kept sample is a success), the features on at some failure,
        #: it was tried (has a kept sample), its fit is due for a refit at the next question
        self.worked = np.zeros(n, dtype=bool)
        self.failed_on = np.zeros((n, w), dtype=np.uint64)
        self.tried = np.zeros(n, dtype=bool)
        self.due = np.ones(n, dtype=bool)
        #: the known effects: their features, their values as bits, the features set to 1
        self.known_mask = np.stack([as_words(sum(1 << f for f, _ in e), w) for e in effects]) if n else self.on.copy()
        self.known_want = np.stack([as_words(sum(v << f for f, v in e), w) for e in effects]) if n else self.on.copy()

    def state(self, state: int) -> np.ndarray:
        """``state`` as words."""
        return as_words(state, self.words)

    def set_fit(self, a: int, best, bound) -> None:
        """Take action ``a``'s new fit (two :class:`~.preconditions.Condition`)."""
        w = self.words
        self.form[a] = _CODE[best.form]
        self.succ[a] = best.successes > 0
        self.on[a] = as_words(best.on, w)
        self.off[a] = as_words(best.off, w)
        self.bform[a] = _CODE[bound.form]
        self.bon[a] = as_words(bound.on, w)
        self.boff[a] = as_words(bound.off, w)
        lits = [f for f, v in best.literals if v == 1] if best.form in ("all", "any") else []
        if len(lits) > self.pos.shape[1]:
            grown = np.full((self.pos.shape[0], len(lits)), -1, dtype=np.int32)
            grown[:, : self.pos.shape[1]] = self.pos
            self.pos = grown
        self.pos[a] = -1
        self.pos[a, : len(lits)] = lits
        self.due[a] = False

    def set_live(self, a: int, worked: bool, failed_on: int, tried: bool, due: bool) -> None:
        """Take action ``a``'s evidence after a sample (or a load)."""
        self.worked[a] = worked
        self.failed_on[a] = as_words(failed_on, self.words)
        self.tried[a] = tried
        self.due[a] = due

    # ------------------------------------------------------------------ questions at one state (s: its words)
    def verdicts(self, idx: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Whether each of ``idx``'s best condition holds at ``s``: 1 yes, 0 no, -1 not known yet."""
        return _holds(self.form[idx], self.on[idx], self.off[idx], s)

    def bound_holds(self, idx: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Whether each of ``idx``'s far edge holds at ``s`` (1, 0, -1 as :meth:`verdicts`)."""
        return _holds(self.bform[idx], self.bon[idx], self.boff[idx], s)

    def new_features(self, idx: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Per action of ``idx``: how many features on at ``s`` were off at all its failures."""
        return np.bitwise_count(s & ~self.failed_on[idx]).sum(axis=1)

    def informative(self, s: np.ndarray) -> np.ndarray:
        """The actions with a known effect that does not hold at ``s``, ascending."""
        return np.flatnonzero((self.known_mask & (s ^ self.known_want)).any(axis=1))


def _holds(form: np.ndarray, on: np.ndarray, off: np.ndarray, s: np.ndarray) -> np.ndarray:
    """:meth:`~.preconditions.Condition.holds` over rows (1 yes, 0 no, -1 unknown)."""
    out = np.ones(len(form), dtype=np.int8)
    conj = form == ALL
    if conj.any():
        miss = ((on[conj] & ~s) | (off[conj] & s)).any(axis=1)
        out[conj] = ~miss
    disj = form == ANY
    if disj.any():
        out[disj] = ((on[disj] & s) | (off[disj] & ~s)).any(axis=1)
    out[form == UNKNOWN] = -1
    return out


class FailureRows:
    """One action's distinct sample states as words, each with its failure count: a read of all its failures
    that agree with a state on some features is then one array operation (:meth:`agreeing`)."""

    __slots__ = ("fails", "rows", "states", "used", "words")

    def __init__(self, counts: dict[int, list[int]], words: int) -> None:
        self.words = words
        self.rows: dict[int, int] = {}
        self.states = np.zeros((max(16, 2 * len(counts)), words), dtype=np.uint64)
        self.fails = np.zeros(len(self.states), dtype=np.int64)
        self.used = 0
        for s, (_, k) in counts.items():
            self.set(s, k)

    def set(self, state: int, fails: int) -> None:
        """``state``'s failure count is now ``fails``."""
        row = self.rows.get(state)
        if row is None:
            if self.used == len(self.states):
                self._grow()
            row = self.rows[state] = self.used
            self.used += 1
            self.states[row] = as_words(state, self.words)
        self.fails[row] = fails

    def drop(self, state: int) -> None:
        """``state`` left the samples."""
        row = self.rows.pop(state, None)
        if row is not None:
            self.fails[row] = 0

    def _grow(self) -> None:
        live = list(self.rows.items())
        n = max(16, 2 * len(live))
        states = np.zeros((n, self.words), dtype=np.uint64)
        fails = np.zeros(n, dtype=np.int64)
        for i, (s, row) in enumerate(live):
            states[i] = self.states[row]
            fails[i] = self.fails[row]
            self.rows[s] = i
        self.states, self.fails, self.used = states, fails, len(live)

    def agreeing(self, want: int, mask: int) -> int:
        """The failures at states whose features in ``mask`` have the values of ``want``."""
        w, m = as_words(want, self.words), as_words(mask, self.words)
        n = self.used
        hit = ~((self.states[:n] ^ w) & m).any(axis=1)
        return int(self.fails[:n][hit].sum())
