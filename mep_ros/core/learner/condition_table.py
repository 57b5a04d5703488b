"""Every action's learned condition and evidence as numpy arrays, and what they say at one state.

:class:`ConditionTable` mirrors, per primitive action, what :class:`~.preconditions.ActionEvidence`
holds: the cached fit (its best condition and the far edge of its version space, as the features
of their literals and the values they require, in 64-bit words) and the live evidence (whether the
action worked, the features never on at its failures, whether its fit is due for a refit). The
evidence writes to it at every sample and refit, so the table always says what the evidence does.
:class:`StateView` answers, for every action at once, what the learner asks at one state (does
the condition hold, is the outcome open, how many features are new to it, is it a goal test), and
at the same state again redoes only the actions that changed; :mod:`.goal_tests` and
:func:`.exploration.choose_primitive` read it. Worlds under :data:`ARRAYS_FROM` actions keep no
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
#: at most this many changed actions are redone one by one at a state (more: as arrays)
ONE_BY_ONE = 8


def as_words(x: int, words: int) -> np.ndarray:
    """A non-negative bitset as ``words`` little-endian 64-bit words."""
    return np.frombuffer(int(x).to_bytes(8 * words, "little"), dtype="<u8")


def _holds3(cond, state: int) -> int:
    """:meth:`~.condition_fit.Condition.holds` as 1, 0 or -1 (unknown; also for no fit yet)."""
    h = cond.holds(state) if cond is not None else None
    return -1 if h is None else int(h)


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


class StateView:
    """What the table says at one state about every action: kept while the state stands, redone only
    for the actions whose rows changed (:attr:`ConditionTable.changed`) when it is asked again at
    the same state.

    Read an action only once its fit is fresh (:meth:`~.preconditions.Preconditions.fresh`): the
    view says what the table holds, and a due fit changes at its refit.

    Args:
        table: the table.
        evidence: per action, its :class:`~.preconditions.ActionEvidence` (to read an AND's
        samples). monotone: failures are read monotonically (features new to an action count).
    """

    def __init__(self, table: ConditionTable, evidence: Sequence, monotone: bool) -> None:
        self.table = table
        self.evidence = evidence
        self.monotone = monotone
        self.state: int | None = None
        self.need = 1

    def at(self, state: int, need: int | None = None) -> StateView:
        """The view at ``state`` (``need``: fewest new features for a goal test, default the last
        one asked)."""
        t = self.table
        need = self.need if need is None else max(1, need)
        if state != self.state or need != self.need or t.overflow["changed"]:
            t.flush()
            self.state, self.need = state, need
            t.overflow["changed"] = False
            self.s = s = t.state(state)
            t.changed.clear()
            #: per action: its best fit holds (1, 0, -1 unknown); features new to it; its known
            #: effect is unmet; its outcome is open and it is a goal test here (both 1, 0, or -1:
            #: its samples decide, :meth:`opened`)
            self.verdict = np.where(t.form == NONE, 1, -1).astype(np.int8)
            rows = np.flatnonzero(t.form <= ANY)  # an AND or an OR: the others need no words
            self.verdict[rows] = _holds(t.form[rows], t.lits[rows], t.vals[rows], s)
            size = state.bit_count()
            self.new = np.full(t.n, size, dtype=np.int64)
            rows = np.flatnonzero(
                t.tried
            )  # only an action that failed can have fewer new features than on
            self.new[rows] = np.bitwise_count(s & t.fresh_on[rows]).sum(axis=1)
            bits = np.zeros(t.n_features + 1, dtype=np.uint8)
            bits[: t.n_features] = _bits(state, t.n_features)
            self.informative = (bits[t.effect_f] != t.effect_v).any(axis=1)
            self.open = self._open(np.arange(t.n))
            self.test = self._test(np.arange(t.n))
            for a in t.odd:
                self._redo(a)
        elif t.changed:
            if len(t.changed) <= ONE_BY_ONE:
                for a in set(t.changed):
                    self._redo(a)
            else:
                t.flush()
                idx = np.unique(np.array(t.changed, dtype=np.int64))
                s = self.s
                self.verdict[idx] = _holds(t.form[idx], t.lits[idx], t.vals[idx], s)
                self.new[idx] = np.bitwise_count(s & t.fresh_on[idx]).sum(axis=1)
                self.open[idx] = self._open(idx)
                self.test[idx] = self._test(idx)
                for a in t.odd.intersection(t.changed):
                    self._redo(a)
            t.changed.clear()
        return self

    def _open(self, idx: np.ndarray) -> np.ndarray:
        """:meth:`~.preconditions.ActionEvidence.open_at` of ``idx`` where the arrays settle it,
        else -1."""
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

    def _test(self, idx: np.ndarray) -> np.ndarray:
        """Whether each of ``idx`` is a goal test here (see :func:`.goal_tests.goal_test`): 1, 0, -1
        (as open)."""
        worked = self.table.worked[idx]
        verdict = self.verdict[idx]
        sure = worked & (
            verdict == 1
        )  # worked and holds here: a test while the samples leave it open
        out = np.where(sure, self.open[idx], 0).astype(np.int8)
        if (
            self.monotone
        ):  # features new to it: never worked and not presumed to fail, or learned to fail
            out[
                ~sure & (self.new[idx] >= self.need) & np.where(worked, verdict == 0, verdict != 0)
            ] = 1
        return out

    def _redo(self, a: int) -> None:
        """Action ``a``'s entries, one by one (what the arrays give, from its fit as conditions)."""
        t, state = self.table, self.state
        fit = t.fits[a]
        best, bound = fit if fit is not None else (None, None)
        v = _holds3(best, state)
        worked, failed_on, _ = t.lives[a]
        new = (state & ~failed_on).bit_count()
        if best is None or best.form == "unknown" or not best.successes:
            o = 0 if self.monotone and not worked and not new else 1
        elif best.form == "all":
            o = 0 if _holds3(bound, state) == 1 else -1
        else:
            o = int(_holds3(bound, state) != v)
        if worked and v == 1:
            test = o
        else:
            test = int(self.monotone and new >= self.need and (v == 0 if worked else v != 0))
        self.verdict[a], self.new[a], self.open[a], self.test[a] = v, new, o, test

    def opened(self, idx: np.ndarray) -> np.ndarray:
        """Whether the outcome of each of ``idx`` (fits fresh) is open here, reading the samples of
        an AND whose far edge fails here (the answer kept until the action or the state changes)."""
        o = self.open[idx]
        hard = np.flatnonzero(o < 0)
        for i, a in zip(hard.tolist(), idx[hard].tolist()):
            o[i] = self._read(a)
        return o == 1

    def tests(self, idx: np.ndarray) -> np.ndarray:
        """The goal tests among ``idx`` (fits fresh), in their order."""
        x = self.test[idx]
        hard = np.flatnonzero(x < 0)
        for i, a in zip(hard.tolist(), idx[hard].tolist()):
            x[i] = self._read(a)
        return idx[x == 1]

    def _read(self, a: int) -> int:
        """Action ``a``'s outcome read from its samples (an AND whose far edge fails here), kept in
        the view."""
        o = int(self.evidence[a].open_at(self.state))
        self.open[a] = o
        if self.test[a] < 0:
            self.test[a] = o
        return o


def _rows(xs: list[int], words: int) -> np.ndarray:
    """Non-negative bitsets as rows of ``words`` little-endian 64-bit words."""
    raw = b"".join(x.to_bytes(8 * words, "little") for x in xs)
    return np.frombuffer(raw, dtype="<u8").reshape(len(xs), words)


def _bits(state: int, n: int) -> np.ndarray:
    """``state``'s first ``n`` bits as 0/1 bytes."""
    raw = np.frombuffer(state.to_bytes(max(1, (n + 7) // 8), "little"), dtype=np.uint8)
    return np.unpackbits(raw, bitorder="little")[:n]


def _holds(form: np.ndarray, lits: np.ndarray, vals: np.ndarray, s: np.ndarray) -> np.ndarray:
    """:meth:`~.condition_fit.Condition.holds` over rows (1 yes, 0 no, -1 unknown)."""
    false = lits & (s ^ vals)  # the literals false at s
    out = np.where(form == ANY, (false != lits).any(axis=1), ~false.any(axis=1)).astype(np.int8)
    out[form == NONE] = 1
    out[form == UNKNOWN] = -1
    return out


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
