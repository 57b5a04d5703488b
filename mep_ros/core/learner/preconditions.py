"""Learned preconditions: per primitive action, its samples and the condition fitted to them, refit
lazily.

Every execution of a primitive action ``a`` from state ``s`` (wherever it happens: random
exploration, inside an arm, or a transition reported through ``observe()``) is a sample
``(s, success)``, where success means that a known effect of ``a`` happened. Samples whose known
effects all held already are uninformative and ignored. :class:`ActionEvidence` keeps one action's
distinct states with their success and failure counts and refits its condition
(:func:`.condition_fit.fit_condition`) when the data contradicted the fit or grew by 5 %; with
``reachable_ties`` the fit's ties go to the features some action was seen to set. In a world of
many actions the evidence also writes to a :class:`.condition_table.ConditionTable`, so questions
about all actions at one state are array operations.

Before an action ever worked (or while it never failed) its condition is unknown (or "none"),
unless the learner presumes one (``consumed_prior``): every feature it consumes (a known effect
``f := 0``) must be on, the STRIPS convention del(a) <= pre(a), until the samples refute it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import numpy as np

from .condition_fit import Condition, Literal, fit_condition
from .condition_table import ARRAYS_FROM, ConditionTable, FailureRows
from .state_view import StateView

#: open_at reads the failures of an action with this many distinct sample states as one array
#: operation
ROWS_FROM = 48


class ActionEvidence:
    """The (state -> success/failure counts) samples of one action and its fitted condition, refit
    lazily."""

    __slots__ = (
        "_failures",
        "_fit",
        "_fit_prefer",
        "_pending",
        "_total",
        "cap",
        "counts",
        "failed_on",
        "index",
        "monotone",
        "n_features",
        "noise",
        "on_worked",
        "prefer",
        "prior",
        "table",
        "worked",
    )

    def __init__(
        self,
        n_features: int,
        noise: float,
        cap: int,
        prior: tuple[Literal, ...] = (),
        monotone: bool = False,
        prefer: Callable[[], int] | None = None,
        on_worked: Callable[[], None] | None = None,
        table: ConditionTable | None = None,
        index: int = 0,
    ) -> None:
        self.counts: dict[int, list[int]] = {}
        #: the features on at some failure of the action, as a bit mask (kept with ``monotone``
        #: only)
        self.failed_on = 0
        #: read a never-working action's failures as monotone (see :meth:`stale`)
        self.monotone = monotone
        #: the presumed condition before any success (the features the action consumes must be on),
        #: or ()
        self.prior = prior
        self.cap = cap
        self.noise = noise
        self.n_features = n_features
        #: the features whose literals win ties at the next fit (see :func:`fit_condition`), or
        #: ``None``
        self.prefer = prefer
        self._fit: tuple[Condition, Condition] | None = None
        #: the samples as arrays, once open_at reads many of them
        self._failures: FailureRows | None = None
        self._fit_prefer = 0
        self._pending = 0
        self._total = 0
        #: successes among the kept samples (0: the action never worked, its condition is unknown)
        self.worked = 0
        #: called when ``worked`` turns from 0 to positive or back (:meth:`Preconditions.reachable`
        #: keeps a cache)
        self.on_worked = on_worked
        #: the table this evidence writes its fit and samples to (row ``index``), or ``None``
        self.table = table
        self.index = index

    def record(self, state: int, success: bool) -> None:
        had = self.worked > 0
        c = self.counts.get(state)
        if c is None:
            if len(self.counts) >= self.cap:
                old = next(iter(self.counts))
                self.worked -= self.counts.pop(old)[0]  # the oldest distinct state goes
                if self._failures is not None:
                    self._failures.drop(old)
            c = self.counts[state] = [0, 0]
        c[0 if success else 1] += 1
        if self._failures is not None and not success:
            self._failures.set(state, c[1])
        self.worked += int(bool(success))
        if (self.worked > 0) is not had and self.on_worked is not None:
            self.on_worked()
        if not success and self.monotone:
            self.failed_on |= state
        self._total += 1
        self._pending += 1
        if self._fit is not None and self._fit[0].holds(state) is not bool(success):
            self._fit = None  # the current condition got this one wrong: refit at the next question
        if self.table is not None:
            self.table.set_live(self.index, self.worked > 0, self.failed_on, True, self.due)

    @property
    def due(self) -> bool:
        """Whether the next question refits (the data contradicted the fit or grew by 5 % since)."""
        return self._fit is None or self._pending > self._total // 20

    def new_features(self, state: int) -> int:
        """How many features on at ``state`` were off at every failure of the action (its candidate
        parents here)."""
        return (state & ~self.failed_on).bit_count()

    def stale(self, state: int) -> bool:
        """Whether the action never worked and every feature on at ``state`` was on at some failure
        of it."""
        return self.monotone and not self.worked and not self.new_features(state)

    def fitted(self) -> tuple[Condition, Condition]:
        """(best, runner-up), refit when the data contradicted the fit or grew by 5 %."""
        if self._fit is None or self._pending > self._total // 20:
            states = list(self.counts)
            self._fit_prefer = self.prefer() if self.prefer is not None else 0
            self._fit = fit_condition(
                states,
                [self.counts[s][0] for s in states],
                [self.counts[s][1] for s in states],
                self.n_features,
                self.noise,
                prefer=self._fit_prefer,
                consumed=sum(1 << f for f, _ in self.prior),
            )
            if self.prior and self._fit[0].form != "any":
                self._fit = self._presumed(self._fit[0])
            self._pending = 0
            if self.table is not None:
                self.table.set_fit(self.index, *self._fit)
        return self._fit

    def _presumed(self, fit: Condition) -> tuple[Condition, Condition]:
        """The fit with the prior (every consumed feature on): before any success the prior AND
        unless failures where it held refute it; after, the prior literals that held at every
        success join an AND (or replace "none"), as a safe model keeps what each success had."""
        if fit.form == "unknown":
            c = Condition("all", self.prior, 0, fit.failures)
            bad = sum(k for st, (_, k) in self.counts.items() if k and c.holds(st))
            if bad > self.noise * fit.failures + 1e-9:
                return fit, fit
            c = Condition("all", self.prior, 0, fit.failures, bad)
            return c, c
        won = [st for st, (n, _) in self.counts.items() if n]
        extra = [
            (f, v)
            for f, v in self.prior
            if (f, v) not in fit.literals and all(st >> f & 1 for st in won)
        ]
        if not extra:
            return self._fit
        c = Condition("all", tuple(sorted((*fit.literals, *extra))), fit.successes)
        bad = sum(k for st, (_, k) in self.counts.items() if k and c.holds(st))
        c = Condition("all", c.literals, fit.successes, fit.failures, bad)
        return c, (self._fit[1] if fit.form == "all" else c)

    def open_at(self, state: int) -> bool:
        """Whether some hypothesis consistent with the samples predicts success at ``state`` and
        another failure.

        For a fitted AND the version space is exact and cheap: the hypotheses are the sets of
        literals that held in (nearly) every success (the far edge) that still exclude (nearly)
        every failure. Failure is predicted by the far edge itself; success by the edge's literals
        true at ``state``, when they exclude the failures. Other forms use the far-edge test of
        :meth:`Preconditions.uncertain`.
        """
        best, bound = self.fitted()
        if best.form == "unknown" or not best.successes:
            return not self.stale(state)
        if best.form != "all":
            return bound.holds(state) != best.holds(state)
        if bound.holds(state):
            return False  # every consistent AND holds here: it works
        want = bound.on & state
        mask = want | (bound.off & ~state)  # the edge's literals true here
        allowed = self.noise * best.failures + 1e-9
        if len(self.counts) >= ROWS_FROM:  # read every failure at once
            if self._failures is None:
                self._failures = FailureRows(self.counts, (self.n_features + 63) // 64 or 1)
            return self._failures.agreeing(want, mask) <= allowed
        bad = 0
        for st, (_, k) in self.counts.items():
            if k and not ((st ^ want) & mask):
                bad += k
                if bad > allowed:
                    return False  # the literals true here do not explain the failures: it fails
        return True

    def to_list(self) -> list[list]:
        return [[str(s), c[0], c[1]] for s, c in self.counts.items()]


def consumed(effect: Sequence[tuple[int, int]]) -> tuple[Literal, ...]:
    """The literals an action presumably needs because it uses them up: ``(f, 1)`` for every effect
    ``f := 0``.

    The STRIPS convention that an action deletes only what it requires (del(a) <= pre(a)).
    """
    return tuple(sorted((int(f), 1) for f, v in effect if int(v) == 0))


class Preconditions:
    """The learned condition of every primitive action of a world (see module docstring)."""

    def __init__(
        self,
        effects: Sequence[Sequence[tuple[int, int]]],
        n_features: int,
        noise: float = 0.2,
        cap: int = 1024,
        consumed_prior: bool = False,
        monotone: bool = False,
        reachable_ties: bool = False,
        arrays: bool | None = None,
    ) -> None:
        self.effects = [tuple(map(tuple, e)) for e in effects]
        self._known = [(sum(1 << f for f, _ in e), sum(v << f for f, v in e)) for e in self.effects]
        self.n_features = n_features
        self.reachable_ties = reachable_ties
        prefer = self.reachable if reachable_ties else None
        #: cache of reachable(), dropped when an action starts or stops working
        self._reachable: int | None = None
        self.monotone = monotone
        #: every action's fit and evidence as arrays, for questions about many actions at one state
        #: (``None`` in a small world: there loops over the actions cost less than numpy's calls)
        if arrays is None:
            arrays = len(self.effects) >= ARRAYS_FROM
        self.table = ConditionTable(self.effects, n_features) if arrays else None
        self.evidence = [
            ActionEvidence(
                n_features,
                noise,
                cap,
                consumed(e) if consumed_prior else (),
                monotone,
                prefer,
                self._forget_reachable,
                self.table,
                a,
            )
            for a, e in enumerate(self.effects)
        ]
        #: the table's answers at the state last asked about (:meth:`StateView.at`), or ``None``
        self.view = (
            StateView(self.table, self.evidence, monotone) if self.table is not None else None
        )

    def _forget_reachable(self) -> None:
        self._reachable = None

    def fresh(self, actions: np.ndarray) -> None:
        """Refit the due fits among ``actions`` (what asking each of them for its condition would
        do)."""
        for a in actions[self.table.due[actions]].tolist():
            self.evidence[a].fitted()

    def reachable(self) -> int:
        """The features some action was seen to set (a known effect ``f := 1`` of an action that
        worked), as a bit mask."""
        out = self._reachable
        if out is None:
            out = 0
            for ev, (_, want) in zip(self.evidence, self._known):
                if ev.worked:
                    out |= want  # the known values as bits: exactly the effects f := 1
            self._reachable = out
        return out

    def observe(self, action: int, before: int, after: int) -> bool | None:
        """Record one execution of ``action``; returns its success (``None`` when uninformative)."""
        mask, want = self._known[action]
        todo = mask & (before ^ want)  # known-effect features not at their value yet
        if not todo:
            return None
        # success: every feature the effect still had to set got its value. One noise flip then
        # cannot pass a failure off as a success (it would, were one changed feature enough, and a
        # rarely working action's condition would lose its true literal to that one sample)
        success = not todo & (after ^ want)
        self.evidence[action].record(before, success)
        return success

    def condition(self, action: int) -> Condition:
        """The current best condition of ``action``."""
        ev = self.evidence[action]
        fit = ev._fit
        if fit is None or ev._pending > ev._total // 20:  # ActionEvidence.due, without the call
            fit = ev.fitted()
        return fit[0]

    def conditions(self, actions: Iterable[int]) -> list[Condition]:
        """:meth:`condition` of each of ``actions``, in order (one call for a long list)."""
        out = []
        evidence = self.evidence
        for a in actions:
            ev = evidence[a]
            fit = ev._fit
            if fit is None or ev._pending > ev._total // 20:
                fit = ev.fitted()
            out.append(fit[0])
        return out

    def holds_at(self, actions: Iterable[int], state: int) -> list[bool | None]:
        """Whether each of ``actions``' current condition holds at ``state``
        (:meth:`Condition.holds`), in order."""
        out = []
        evidence = self.evidence
        for a in actions:
            ev = evidence[a]
            fit = ev._fit
            if fit is None or ev._pending > ev._total // 20:
                fit = ev.fitted()
            out.append(fit[0].holds(state))
        return out

    def key(self, action: int) -> tuple:
        """(action, form, literals) of ``action``'s current condition: equal keys, the same learned
        condition."""
        c = self.condition(action)
        return (action, c.form, c.literals)

    def edge(self, action: int) -> Condition:
        """The far edge of the best fit's version space (an OR's: every never-refuted literal)."""
        return self.evidence[action].fitted()[1]

    def uncertain(self, action: int, state: int) -> bool:
        """Whether the data leave open if ``action`` works at ``state``: the best fit and the far
        edge of its version space disagree there (for an OR: no chosen literal holds but another
        never-refuted one does), or nothing is known yet."""
        ev = self.evidence[action]
        best, bound = ev.fitted()
        if best.form == "unknown":
            return not ev.stale(state)
        return bound.holds(state) != best.holds(state)

    def open_at(self, action: int, state: int) -> bool:
        """Whether the samples leave open if ``action`` works at ``state`` (see
        :meth:`ActionEvidence.open_at`)."""
        return self.evidence[action].open_at(state)

    def refresh(self) -> None:
        """Refit every condition that has unseen samples or whose tie preference moved since its fit
        (so a saved and a loaded library decide alike)."""
        reach = self.reachable() if self.reachable_ties else 0
        for ev in self.evidence:
            if ev._fit is None or ev._pending or ev._fit_prefer != reach:
                ev._fit = None
                ev.fitted()

    def to_list(self) -> list[list[list]]:
        return [ev.to_list() for ev in self.evidence]

    def load(self, data: Iterable[Iterable[Sequence]]) -> None:
        """Restore the samples saved by :meth:`to_list` (same action order)."""
        data = list(data)
        if len(data) != len(self.evidence):
            raise ValueError(f"conditions: {len(data)} actions, expected {len(self.evidence)}")
        for ev, rows in zip(self.evidence, data):
            ev.counts.clear()
            ev._failures = None
            ev.failed_on = 0
            ev.worked = 0
            for s, k, m in rows:
                k, m = int(k), int(m)
                if k < 0 or m < 0:
                    raise ValueError("conditions: negative counts")
                ev.counts[int(s)] = [k, m]
                ev._total += k + m
                ev.worked += k
                if m and ev.monotone:
                    ev.failed_on |= int(s)
            ev._fit = None
            ev._pending = 0
            if self.table is not None:
                self.table.set_live(ev.index, ev.worked > 0, ev.failed_on, bool(ev.counts), True)
        self._reachable = None
