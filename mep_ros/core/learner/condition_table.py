"""Every action's learned condition and evidence as numpy arrays (a world of many actions).

:class:`ConditionTable` mirrors, per primitive action, what :class:`~.preconditions.ActionEvidence`
holds: the cached fit (its best condition and the far edge of its version space, as the features
of their literals and the values they require, in 64-bit words) and the live evidence (whether the
action worked, the features never on at its failures, whether its fit is due for a refit). The
evidence writes to it at every sample and refit (the arrays themselves at the next
:meth:`~ConditionTable.flush`), so the table always says what the evidence does; what it says at
one state is :class:`.state_view.StateView`. :class:`FailureRows` is one action's samples as
words, for reading all its failures at once. Worlds under :data:`ARRAYS_FROM` actions keep no
table: loops over their actions cost less than numpy's calls.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: form codes of :attr:`ConditionTable.form` (the order of :data:`.condition_fit.FORMS`)
ALL, ANY, NONE, UNKNOWN = 0, 1, 2, 3
_CODE = {"all": ALL, "any": ANY, "none": NONE, "unknown": UNKNOWN}
#: from this many actions the learner keeps a table (below it, loops over the actions cost less than
#: numpy's calls)
ARRAYS_FROM = 100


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
        n = self.n = len(effects)
        w = self.words = max(1, (n_features + 63) // 64)
        self.n_features = n_features
        #: the best fit: form code, successes > 0, its literals' features and their required values
        #: (words)
        self.form = np.full(n, UNKNOWN, dtype=np.int8)
        self.succ = np.zeros(n, dtype=bool)
        self.lits = np.zeros((n, w), dtype=np.uint64)
        self.vals = np.zeros((n, w), dtype=np.uint64)
        #: the far edge of the best fit's version space, the same way
        self.bform = np.full(n, UNKNOWN, dtype=np.int8)
        self.blits = np.zeros((n, w), dtype=np.uint64)
        self.bvals = np.zeros((n, w), dtype=np.uint64)
        #: the same fits as conditions (best, edge), ``None`` before the first; and each one's
        #: positive literals
        self.fits: list[tuple | None] = [None] * n
        self.pos_lists: list[list[int]] = [[] for _ in range(n)]
        #: the live evidence as Python values: (worked, the features on at some failure, tried)
        self.lives: list[tuple[bool, int, bool]] = [(False, 0, False)] * n
        #: actions whose rows the arrays do not show yet (:meth:`flush`)
        self.pending: set[int] = set()
        #: actions whose fit needs a feature both on and off (read one by one: :meth:`StateView.at`)
        self.odd: set[int] = set()
        #: per action, the features of the best fit's positive literals in their order (an AND or OR
        #: only), -1 after
        self.pos = np.full((n, 1), -1, dtype=np.int32)
        #: live evidence: the action worked (a kept sample is a success), the features never on at a
        #: failure, it was tried (has a kept sample), its fit is due for a refit (written at once,
        #: with the due set)
        self.worked = np.zeros(n, dtype=bool)
        self.fresh_on = np.full((n, w), ~np.uint64(0), dtype=np.uint64)
        self.tried = np.zeros(n, dtype=bool)
        self.due = np.ones(n, dtype=bool)
        self.due_set = set(range(n))
        #: the known effects: their features, their values as bits
        self.known_mask = np.zeros((n, w), dtype=np.uint64)
        self.known_want = np.zeros((n, w), dtype=np.uint64)
        for a, e in enumerate(effects):
            self.known_mask[a] = as_words(sum(1 << f for f, _ in e), w)
            self.known_want[a] = as_words(sum(v << f for f, v in e), w)
        #: the known effects as (feature, value) columns, padded with the feature ``n_features`` at
        #: value 0
        width = max([len(e) for e in effects] + [1])
        self.effect_f = np.full((n, width), n_features, dtype=np.int64)
        self.effect_v = np.zeros((n, width), dtype=np.uint8)
        for a, e in enumerate(effects):
            for j, (f, v) in enumerate(e):
                self.effect_f[a, j], self.effect_v[a, j] = int(f), int(v)
        #: actions whose rows changed since the :class:`StateView` last looked (it empties the list)
        self.changed: list[int] = []
        #: actions whose positive literals or form changed (``shaped``), or whether they worked,
        #: were tried or their failures (``lived``), since the goal chain last looked (it empties
        #: them)
        self.shaped: list[int] = []
        self.lived: list[int] = []
        #: a list grew past the actions' count unread: its reader must start afresh
        self.overflow = {"changed": False, "chain": False}

    def state(self, state: int) -> np.ndarray:
        """``state`` as words."""
        return as_words(state, self.words)

    def set_fit(self, a: int, best, bound) -> None:
        """Take action ``a``'s new fit (two :class:`~.condition_fit.Condition`); the arrays at the
        next :meth:`flush`."""
        form = _CODE[best.form]
        lits = [f for f, v in best.literals if v == 1] if form in (ALL, ANY) else []
        old = self.fits[a]
        if (
            form != UNKNOWN if old is None else form != _CODE[old[0].form]
        ) or lits != self.pos_lists[a]:
            self._log(self.shaped, a, "chain")
        self.pos_lists[a] = lits
        self.fits[a] = (best, bound)
        if (
            best.on & best.off or bound.on & bound.off
        ):  # a feature both on and off: the words cannot say it
            self.odd.add(a)
        else:
            self.odd.discard(a)
        self.due[a] = False
        self.due_set.discard(a)
        self.pending.add(a)
        self._log(self.changed, a, "changed")

    def set_live(self, a: int, worked: bool, failed_on: int, tried: bool, due: bool) -> None:
        """Take action ``a``'s evidence after a sample (or a load); the arrays at the next
        :meth:`flush`."""
        old = self.lives[a]
        if old != (worked, failed_on, tried):
            self._log(self.lived, a, "chain")
            self.lives[a] = (worked, failed_on, tried)
            self.pending.add(a)
        if due != self.due[a]:
            self.due[a] = due
            if due:
                self.due_set.add(a)
            else:
                self.due_set.discard(a)
        self._log(self.changed, a, "changed")

    def flush(self) -> None:
        """Write the rows of the actions whose fit or evidence changed since the last flush into the
        arrays."""
        if not self.pending:
            return
        ids = sorted(self.pending)
        self.pending.clear()
        idx = np.array(ids, dtype=np.int64)
        fits = [self.fits[a] for a in ids]
        best = [f[0] if f is not None else None for f in fits]
        bound = [f[1] if f is not None else None for f in fits]
        self.form[idx] = [_CODE[c.form] if c is not None else UNKNOWN for c in best]
        self.succ[idx] = [c is not None and c.successes > 0 for c in best]
        self.bform[idx] = [_CODE[c.form] if c is not None else UNKNOWN for c in bound]
        w = self.words
        self.lits[idx] = _rows([c.on | c.off if c is not None else 0 for c in best], w)
        self.vals[idx] = _rows([c.on if c is not None else 0 for c in best], w)
        self.blits[idx] = _rows([c.on | c.off if c is not None else 0 for c in bound], w)
        self.bvals[idx] = _rows([c.on if c is not None else 0 for c in bound], w)
        width = max(len(self.pos_lists[a]) for a in ids)
        if width > self.pos.shape[1]:
            grown = np.full((self.n, width), -1, dtype=np.int32)
            grown[:, : self.pos.shape[1]] = self.pos
            self.pos = grown
        rows = np.full((len(ids), self.pos.shape[1]), -1, dtype=np.int32)
        for i, a in enumerate(ids):
            rows[i, : len(self.pos_lists[a])] = self.pos_lists[a]
        self.pos[idx] = rows
        lives = [self.lives[a] for a in ids]
        self.worked[idx] = [x[0] for x in lives]
        self.tried[idx] = [x[2] for x in lives]
        self.fresh_on[idx] = ~_rows([x[1] for x in lives], w)

    def _log(self, log: list[int], a: int, reader: str) -> None:
        if len(log) > self.n:  # nobody read it for long: the reader starts afresh instead
            log.clear()
            self.overflow[reader] = True
        log.append(a)


def _rows(xs: list[int], words: int) -> np.ndarray:
    """Non-negative bitsets as rows of ``words`` little-endian 64-bit words."""
    raw = b"".join(x.to_bytes(8 * words, "little") for x in xs)
    return np.frombuffer(raw, dtype="<u8").reshape(len(xs), words)


class FailureRows:
    """One action's distinct sample states as words, each with its failure count: a read of all its
    failures that agree with a state on some features is then one array operation
    (:meth:`agreeing`)."""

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
