"""What the learned conditions say at one state about every action, kept while the state stands.

:class:`StateView` answers from a :class:`~.condition_table.ConditionTable` what the learner asks
of many actions at one state: does the condition hold, how many features are new to the action,
is its known effect unmet, is its outcome open, is it a goal test. Asked again at the same state,
it redoes only the actions whose rows changed (a few one by one, from their fits as conditions);
:mod:`.goal_tests` and :func:`.exploration.choose_primitive` read it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .condition_table import ALL, ANY, NONE, UNKNOWN, ConditionTable

#: at most this many changed actions are redone one by one at a state (more: as arrays)
ONE_BY_ONE = 8


def _holds3(cond, state: int) -> int:
    """:meth:`~.condition_fit.Condition.holds` as 1, 0 or -1 (unknown; also for no fit yet)."""
    h = cond.holds(state) if cond is not None else None
    return -1 if h is None else int(h)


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
            self.open = self._open(slice(None))
            self.test = self._test(slice(None))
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

    def _open(self, idx: np.ndarray | slice) -> np.ndarray:
        """:meth:`~.preconditions.ActionEvidence.open_at` of ``idx`` where the arrays settle it,
        else -1."""
        t = self.table
        form = t.form[idx]
        out = np.ones(len(form), dtype=np.int8)
        unknown = (form == UNKNOWN) | ~t.succ[idx]
        if self.monotone:  # open unless stale: never worked and nothing new to it here
            out[unknown & ~t.worked[idx] & (self.new[idx] == 0)] = 0
        known = np.flatnonzero(~unknown)
        if len(known):
            k = known if isinstance(idx, slice) else idx[known]
            bound = _holds(t.bform[k], t.blits[k], t.bvals[k], self.s)
            conj = form[known] == ALL
            out[known] = np.where(conj, np.where(bound == 1, 0, -1), bound != self.verdict[k])
        return out

    def _test(self, idx: np.ndarray | slice) -> np.ndarray:
        """Whether each of ``idx`` is a goal test here (see :func:`.goal_tests.goal_test`): 1, 0, -1
        (as open)."""
        worked = self.table.worked[idx]
        verdict = self.verdict[idx]
        # worked and holds here: a test while the samples leave it open
        sure = worked & (verdict == 1)
        out = np.where(sure, self.open[idx], 0).astype(np.int8)
        if self.monotone:
            # features new to it: never worked and not presumed to fail, or learned to fail
            new = self.new[idx] >= self.need
            out[~sure & new & np.where(worked, verdict == 0, verdict != 0)] = 1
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
