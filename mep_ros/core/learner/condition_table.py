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
#: from this many actions the learner keeps a table (below it, loops over the actions cost less than numpy's calls)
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
        #: the best fit: form code, successes > 0, its literals' features and their required values (words)
        self.form = np.full(n, UNKNOWN, dtype=np.int8)
        self.succ = np.zeros(n, dtype=bool)
        self.lits = np.zeros((n, w), dtype=np.uint64)
        self.vals = np.zeros((n, w), dtype=np.uint64)
        #: the far edge of the best fit's version space, the same way
        self.bform = np.full(n, UNKNOWN, dtype=np.int8)
        self.blits = np.zeros((n, w), dtype=np.uint64)
        self.bvals = np.zeros((n, w), dtype=np.uint64)
        #: per action, the features of the best fit's positive literals in their order (an AND or OR only), -1 after
        self.pos = np.full((n, 1), -1, dtype=np.int32)
        #: live evidence: the action worked (a kept sample is a success), the features never on at its failures,
        #: it was tried (has a kept sample), its fit is due for a refit at the next question
        self.worked = np.zeros(n, dtype=bool)
        self.fresh_on = np.full((n, w), ~np.uint64(0), dtype=np.uint64)
        self.tried = np.zeros(n, dtype=bool)
        self.due = np.ones(n, dtype=bool)
        #: the known effects: their features, their values as bits
        self.known_mask = np.zeros((n, w), dtype=np.uint64)
        self.known_want = np.zeros((n, w), dtype=np.uint64)
        for a, e in enumerate(effects):
            self.known_mask[a] = as_words(sum(1 << f for f, _ in e), w)
            self.known_want[a] = as_words(sum(v << f for f, v in e), w)
        #: actions whose rows changed since the :class:`StateView` last looked (it empties the list)
        self.changed: list[int] = []
        self.overflow = False
        #: a clock that ticks at every change that can move a goal chain, and per action when it last did so: its
        #: positive literals or form (``shape``); whether it worked, was tried, or its failures (``live``)
        self.clock = 0
        self.shape = np.zeros(n, dtype=np.int64)
        self.live = np.zeros(n, dtype=np.int64)

    def state(self, state: int) -> np.ndarray:
        """``state`` as words."""
        return as_words(state, self.words)

    def set_fit(self, a: int, best, bound) -> None:
        """Take action ``a``'s new fit (two :class:`~.preconditions.Condition`)."""
        w = self.words
        form = _CODE[best.form]
        lits = [f for f, v in best.literals if v == 1] if form in (ALL, ANY) else []
        row = self.pos[a].tolist()
        if form != self.form[a] or row[: len(lits)] != lits or (len(row) > len(lits) and row[len(lits)] >= 0):
            self.clock += 1
            self.shape[a] = self.clock
        if len(lits) > self.pos.shape[1]:
            grown = np.full((self.n, len(lits)), -1, dtype=np.int32)
            grown[:, : self.pos.shape[1]] = self.pos
            self.pos = grown
        self.pos[a] = -1
        self.pos[a, : len(lits)] = lits
        self.form[a] = form
        self.succ[a] = best.successes > 0
        self.lits[a] = as_words(best.on | best.off, w) if best.literals else 0
        self.vals[a] = as_words(best.on, w) if best.on else 0
        self.bform[a] = _CODE[bound.form]
        self.blits[a] = as_words(bound.on | bound.off, w) if bound.literals else 0
        self.bvals[a] = as_words(bound.on, w) if bound.on else 0
        self.due[a] = False
        self._changed(a)

    def set_live(self, a: int, worked: bool, failed_on: int, tried: bool, due: bool) -> None:
        """Take action ``a``'s evidence after a sample (or a load)."""
        fresh_on = ~as_words(failed_on, self.words)
        if worked != self.worked[a] or tried != self.tried[a] or not np.array_equal(fresh_on, self.fresh_on[a]):
            self.clock += 1
            self.live[a] = self.clock
        self.worked[a] = worked
        self.fresh_on[a] = fresh_on
        self.tried[a] = tried
        self.due[a] = due
        self._changed(a)

    def _changed(self, a: int) -> None:
        if len(self.changed) > self.n:  # nobody looked for long: the view starts afresh instead
            self.changed.clear()
            self.overflow = True
        self.changed.append(a)


class StateView:
    """What the table says at one state about every action: kept while the state stands, redone only for the
    actions whose rows changed (:attr:`ConditionTable.changed`) when it is asked again at the same state.

    Read an action only once its fit is fresh (:meth:`~.preconditions.Preconditions.fresh`): the view says what
    the table holds, and a due fit changes at its refit.
    """

    def __init__(self, table: ConditionTable, evidence: Sequence, monotone: bool) -> None:
        self.table = table
        self.evidence = evidence
        self.monotone = monotone
        self.state: int | None = None

    def at(self, state: int) -> StateView:
        """The view at ``state``, every row of a changed action redone."""
        t = self.table
        if state != self.state or t.overflow:
            self.state = state
            t.overflow = False
            self.s = s = t.state(state)
            t.changed.clear()
            #: per action: its best fit holds (1, 0, -1 unknown); features new to it; its known effect is unmet;
            #: its outcome is open (1, 0, -1: the samples decide, :meth:`opened`)
            self.verdict = _holds(t.form, t.lits, t.vals, s)
            self.new = np.bitwise_count(s & t.fresh_on).sum(axis=1)
            self.informative = (t.known_mask & (s ^ t.known_want)).any(axis=1)
            self.open = self._open(np.arange(t.n))
        elif t.changed:
            idx = np.unique(np.array(t.changed, dtype=np.int64))
            t.changed.clear()
            s = self.s
            self.verdict[idx] = _holds(t.form[idx], t.lits[idx], t.vals[idx], s)
            self.new[idx] = np.bitwise_count(s & t.fresh_on[idx]).sum(axis=1)
            self.open[idx] = self._open(idx)
        return self

    def _open(self, idx: np.ndarray) -> np.ndarray:
        """:meth:`~.preconditions.ActionEvidence.open_at` of ``idx`` where the arrays settle it, else -1."""
        t = self.table
        out = np.ones(len(idx), dtype=np.int8)
        form = t.form[idx]
        unknown = (form == UNKNOWN) | ~t.succ[idx]
        if self.monotone:  # open unless stale: never worked and nothing new to it here
            out[unknown & ~t.worked[idx] & (self.new[idx] == 0)] = 0
        known = np.flatnonzero(~unknown)
        if len(known):
            k = idx[known]
            bound = _holds(t.bform[k], t.blits[k], t.bvals[k], self.s)
            conj = form[known] == ALL
            out[known] = np.where(conj, np.where(bound == 1, 0, -1), bound != self.verdict[k])
        return out

    def opened(self, idx: np.ndarray) -> np.ndarray:
        """Whether the outcome of each of ``idx`` (fits fresh) is open here, reading the samples of an AND whose
        far edge fails here (the answer kept until the action or the state changes)."""
        o = self.open[idx]
        hard = np.flatnonzero(o < 0)
        if len(hard):
            evidence, state = self.evidence, self.state
            for i, a in zip(hard.tolist(), idx[hard].tolist()):
                o[i] = self.open[a] = evidence[a].open_at(state)
        return o == 1


def _holds(form: np.ndarray, lits: np.ndarray, vals: np.ndarray, s: np.ndarray) -> np.ndarray:
    """:meth:`~.preconditions.Condition.holds` over rows (1 yes, 0 no, -1 unknown)."""
    false = lits & (s ^ vals)  # the literals false at s
    out = np.where(form == ANY, (false != lits).any(axis=1), ~false.any(axis=1)).astype(np.int8)
    out[form == NONE] = 1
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
