"""Learned preconditions: per primitive action, the smallest conjunction or disjunction of literals explaining its outcomes.

Every execution of a primitive action ``a`` from state ``s`` (wherever it happens: random
exploration, inside an arm, or a transition reported through ``observe()``) is a sample
``(s, success)``, where success means that a known effect of ``a`` happened. Samples whose known
effects all held already are uninformative and ignored. From the distinct states (with their
success and failure counts) :func:`fit_condition` fits, by greedy set cover,

- the smallest AND of literals that holds in (nearly) all success states and is violated by the
  failure states, and
- the smallest OR of literals that holds in (nearly) no failure state and covers the success
  states,

and keeps the better fit (errors plus half an error per literal; "none" when the action never
failed). Where literals explain the samples equally (a condition from one success: every feature
on there and at no failure does), positive ones win, and among them (``reachable_ties``) those of
a feature some action has been seen to set, so the condition names what the learner can reach
rather than a feature that only noise turned on. A literal is ``(feature, value)``, so
``value == 0`` (a feature that must be off) is as expressible as ``value == 1``. ``noise`` is the
share of contrary samples a literal may have and still be a candidate, so a few noise-flipped
outcomes do not hide the true condition.

Before an action ever worked its condition is unknown, unless the learner presumes one
(``consumed_prior``): every feature the action consumes (a known effect ``f := 0``) must be on,
the STRIPS convention del(a) <= pre(a), until failures where it held refute it (:func:`consumed`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .condition_table import ARRAYS_FROM, ConditionTable, FailureRows, StateView

#: Condition forms: all literals (AND), any literal (OR), no condition, not known yet.
FORMS = ("all", "any", "none", "unknown")
#: A literal: (feature index, required value 0/1).
Literal = tuple[int, int]
#: open_at reads the failures of an action with this many distinct sample states as one array operation
ROWS_FROM = 48
#: Cost of one literal in the fit score, in errors (the smaller hypothesis wins near-ties).
LITERAL_COST = 0.5


@dataclass(frozen=True)
class Condition:
    """A learned condition and its evidence (weighted counts of samples)."""

    form: str
    literals: tuple[Literal, ...] = ()
    successes: int = 0
    failures: int = 0
    errors: int = 0
    #: per literal (for the far edge of an OR's version space): its share of the credit for the successes,
    #: each success split evenly among the never-refuted literals that held there (1.0 = the most credited)
    credit: tuple[float, ...] = ()
    #: the features of the literals that must be on, and of those that must be off, as bit masks (for holds)
    on: int = field(default=0, init=False, repr=False, compare=False)
    off: int = field(default=0, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        on = off = 0
        for f, v in self.literals:
            if v:
                on |= 1 << f
            else:
                off |= 1 << f
        object.__setattr__(self, "on", on)
        object.__setattr__(self, "off", off)

    def holds(self, state: int) -> bool | None:
        """Whether the condition holds in ``state`` (``None`` while it is unknown)."""
        form = self.form
        if form == "all":
            return state & self.on == self.on and not state & self.off
        if form == "any":
            return bool(state & self.on) or bool(self.off & ~state)
        return None if form == "unknown" else True

    def unmet(self, state: int) -> list[Literal]:
        """The literals that are false in ``state``."""
        return [(f, v) for f, v in self.literals if ((state >> f) & 1) != v]

    @property
    def score(self) -> float:
        return self.errors + LITERAL_COST * len(self.literals)


def _rows(states: Sequence[int], n_features: int) -> np.ndarray:
    nbytes = max(1, (n_features + 7) // 8)
    buf = b"".join(int(s).to_bytes(nbytes, "little") for s in states)
    bits = np.unpackbits(np.frombuffer(buf, dtype=np.uint8).reshape(len(states), nbytes), axis=1, bitorder="little")
    return bits[:, :n_features].astype(np.float64)


def _greedy(cover: np.ndarray, weights: np.ndarray, cand: np.ndarray, penalty: np.ndarray, max_literals: int,
            bonus: np.ndarray) -> list[int]:
    """Greedy set cover: columns of ``cover`` (which rows a literal covers) until no gain is left."""
    uncovered = weights.copy()
    chosen: list[int] = []
    while len(chosen) < max_literals and uncovered.sum() > 0:
        gain = uncovered @ cover
        score = np.where(cand, gain - penalty + bonus, -np.inf)
        best = int(np.argmax(score))
        if not np.isfinite(score[best]) or gain[best] <= 0 or score[best] <= 0:
            break
        chosen.append(best)
        uncovered = uncovered * (1.0 - cover[:, best])
    return chosen


def _prune(chosen: list[int], lit: np.ndarray, ws: np.ndarray, wf: np.ndarray, conj: bool) -> list[int]:
    """Backward elimination after the greedy cover: drop a literal while that lowers errors + LITERAL_COST per literal.

    Greedy set cover can pick a literal that is merely correlated with the true parents early (it excluded
    the most failures), and then the true parent too; the first one is redundant afterwards.
    """

    def score(cols: list[int]) -> float:
        if not cols:
            sat = np.full(lit.shape[0], 1.0 if conj else 0.0)
        else:
            sat = lit[:, cols].min(axis=1) if conj else lit[:, cols].max(axis=1)
        return float(ws @ (1.0 - sat) + wf @ sat) + LITERAL_COST * len(cols)

    chosen = list(chosen)
    best = score(chosen)
    while len(chosen) > (1 if conj else 2):
        trials = [(score(chosen[:i] + chosen[i + 1:]), i) for i in range(len(chosen))]
        sc, i = min(trials)
        if sc >= best - 1e-9:
            break
        best = sc
        del chosen[i]
    return chosen


def fit_condition(states: Sequence[int], succ: Sequence[float], fail: Sequence[float], n_features: int,
                  noise: float = 0.2, max_literals: int = 8, prune: bool = True,
                  prefer: int = 0) -> tuple[Condition, Condition]:
    """The best condition for the samples, and the far edge of its version space (see below).

    Args:
        states: distinct start states.
        succ: per state, how often the action succeeded there.
        fail: per state, how often it failed there.
        n_features: number of features.
        noise: share of contrary samples a candidate literal may have.
        max_literals: most literals of a fitted condition.
        prune: drop redundant literals of the greedy cover (:func:`_prune`).
        prefer: bit mask of features whose positive literal wins a tie over another positive literal.
    """
    ws = np.asarray(succ, dtype=float)
    wf = np.asarray(fail, dtype=float)
    ns, nf = float(ws.sum()), float(wf.sum())
    if ns <= 0 or not len(states):
        c = Condition("unknown", (), int(ns), int(nf), 0)
        return c, c
    x = _rows(states, n_features)
    lit = np.concatenate([x, 1.0 - x], axis=1)  # column f: feature f == 1; column F + f: feature f == 0
    names = [(f, 1) for f in range(n_features)] + [(f, 0) for f in range(n_features)]
    # ties: positive literals first, among them the preferred features'
    bonus = np.concatenate([1e-6 + 1e-6 * _rows([prefer], n_features)[0], np.zeros(n_features)])
    sat_s = ws @ lit
    sat_f = wf @ lit
    fits = [Condition("none", (), int(ns), int(nf), round(nf))]
    # AND: candidates hold in (nearly) every success; each chosen literal excludes failures
    cand = sat_s >= (1.0 - noise) * ns - 1e-9
    chosen = _greedy(1.0 - lit, wf, cand, ns - sat_s, max_literals, bonus)
    if chosen and prune:
        chosen = _prune(chosen, lit, ws, wf, True)
    if chosen:
        all_sat = lit[:, chosen].min(axis=1)
        err = float(ws @ (1.0 - all_sat) + wf @ all_sat)
        fits.append(Condition("all", tuple(names[i] for i in chosen), int(ns), int(nf), round(err)))
    # OR: candidates hold in (nearly) no failure; each chosen literal covers successes
    cand = sat_f <= noise * nf + 1e-9
    # each success is split among the candidates that held there, so a literal seen in sparse successes
    # (where little else could explain them) outranks one that is merely on in most rich states
    w_or = ws / np.maximum(lit[:, cand].sum(axis=1), 1.0)
    chosen = _greedy(lit, w_or, cand, sat_f * (w_or.sum() / max(ns, 1e-12)), max_literals, bonus)
    if len(chosen) >= 3 and prune:
        chosen = _prune(chosen, lit, ws, wf, False)
    if len(chosen) >= 2:
        any_sat = lit[:, chosen].max(axis=1)
        err = float(wf @ any_sat + ws @ (1.0 - any_sat))
        fits.append(Condition("any", tuple(names[i] for i in chosen), int(ns), int(nf), round(err)))
    order = {"none": 0, "all": 1, "any": 2}
    fits.sort(key=lambda c: (c.score, len(c.literals), order[c.form]))
    best = fits[0]
    # the far edge of the version space of the best's form: for an OR, every literal that never holds in a
    # failure and holds in some success (any of them might be a parent); for an AND, every literal that holds
    # in (nearly) all successes. Where this edge and the best fit disagree, a sample separates them.
    if best.form == "any":
        edge = np.flatnonzero((sat_f <= noise * nf + 1e-9) & (sat_s > 0))
        held = lit[:, edge]
        share = ws / np.maximum(held.sum(axis=1), 1.0)
        credit = share @ held
        credit = credit / max(float(credit.max()), 1e-12)
        bound = Condition("any", tuple(names[i] for i in edge), int(ns), int(nf), 0, tuple(float(c) for c in credit))
    elif best.form == "all":
        edge = np.flatnonzero(sat_s >= (1.0 - noise) * ns - 1e-9)
        bound = Condition("all", tuple(names[i] for i in edge), int(ns), int(nf), 0)
    else:
        bound = best
    return best, bound


class ActionEvidence:
    """The (state -> success/failure counts) samples of one action and its fitted condition, refit lazily."""

    __slots__ = ("_failures", "_fit", "_fit_prefer", "_pending", "_total", "cap", "counts", "failed_on", "index", "monotone",
                 "n_features", "noise", "on_worked", "prefer", "prior", "table", "worked")

    def __init__(self, n_features: int, noise: float, cap: int, prior: tuple[Literal, ...] = (),
                 monotone: bool = False, prefer: Callable[[], int] | None = None,
                 on_worked: Callable[[], None] | None = None, table: ConditionTable | None = None,
                 index: int = 0) -> None:
        self.counts: dict[int, list[int]] = {}
        #: the features on at some failure of the action, as a bit mask (kept with ``monotone`` only)
        self.failed_on = 0
        #: read a never-working action's failures as monotone (see :meth:`stale`)
        self.monotone = monotone
        #: the presumed condition before any success (the features the action consumes must be on), or ()
        self.prior = prior
        self.cap = cap
        self.noise = noise
        self.n_features = n_features
        #: the features whose literals win ties at the next fit (see :func:`fit_condition`), or ``None``
        self.prefer = prefer
        self._fit: tuple[Condition, Condition] | None = None
        self._failures: FailureRows | None = None  # the samples as arrays, once open_at reads many of them
        self._fit_prefer = 0
        self._pending = 0
        self._total = 0
        #: successes among the kept samples (0: the action never worked, its condition is unknown)
        self.worked = 0
        #: called when ``worked`` turns from 0 to positive or back (:meth:`Preconditions.reachable` keeps a cache)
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
        """How many features on at ``state`` were off at every failure of the action (its candidate parents here)."""
        return (state & ~self.failed_on).bit_count()

    def stale(self, state: int) -> bool:
        """Whether the action never worked and every feature on at ``state`` was on at some failure of it."""
        return self.monotone and not self.worked and not self.new_features(state)

    def fitted(self) -> tuple[Condition, Condition]:
        """(best, runner-up), refit when the data contradicted the fit or grew by 5 %."""
        if self._fit is None or self._pending > self._total // 20:
            states = list(self.counts)
            self._fit_prefer = self.prefer() if self.prefer is not None else 0
            self._fit = fit_condition(states, [self.counts[s][0] for s in states],
                                      [self.counts[s][1] for s in states], self.n_features, self.noise,
                                      prefer=self._fit_prefer)
            if self._fit[0].form == "unknown" and self.prior:
                self._fit = self._presumed(self._fit[0])
            self._pending = 0
            if self.table is not None:
                self.table.set_fit(self.index, *self._fit)
        return self._fit

    def _presumed(self, unknown: Condition) -> tuple[Condition, Condition]:
        """Before any success: the prior AND (every consumed feature on) unless the failures refute it."""
        presumed = Condition("all", self.prior, 0, unknown.failures)
        bad = sum(k for st, (_, k) in self.counts.items() if k and presumed.holds(st))
        if bad > self.noise * unknown.failures + 1e-9:
            return unknown, unknown
        c = Condition("all", self.prior, 0, unknown.failures, bad)
        return c, c

    def open_at(self, state: int) -> bool:
        """Whether some hypothesis consistent with the samples predicts success at ``state`` and another failure.

        For a fitted AND the version space is exact and cheap: the hypotheses are the sets of literals
        that held in (nearly) every success (the far edge) that still exclude (nearly) every failure.
        Failure is predicted by the far edge itself; success by the edge's literals true at ``state``,
        when they exclude the failures. Other forms use the far-edge test of :meth:`Preconditions.uncertain`.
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
    """The literals an action presumably needs because it uses them up: ``(f, 1)`` for every effect ``f := 0``.

    The STRIPS convention that an action deletes only what it requires (del(a) <= pre(a)).
    """
    return tuple(sorted((int(f), 1) for f, v in effect if int(v) == 0))


class Preconditions:
    """The learned condition of every primitive action of a world (see module docstring)."""

    def __init__(self, effects: Sequence[Sequence[tuple[int, int]]], n_features: int, noise: float = 0.2,
                 cap: int = 1024, consumed_prior: bool = False, monotone: bool = False,
                 reachable_ties: bool = False, arrays: bool | None = None) -> None:
        self.effects = [tuple(map(tuple, e)) for e in effects]
        self._known = [(sum(1 << f for f, _ in e), sum(v << f for f, v in e)) for e in self.effects]
        self.n_features = n_features
        self.reachable_ties = reachable_ties
        prefer = self.reachable if reachable_ties else None
        self._reachable: int | None = None  # cache of reachable(), dropped when an action starts or stops working
        self.monotone = monotone
        #: every action's fit and evidence as arrays, for questions about many actions at one state (``None``
        #: in a small world: there loops over the actions cost less than numpy's calls)
        if arrays is None:
            arrays = len(self.effects) >= ARRAYS_FROM
        self.table = ConditionTable(self.effects, n_features) if arrays else None
        self.evidence = [ActionEvidence(n_features, noise, cap, consumed(e) if consumed_prior else (), monotone,
                                        prefer, self._forget_reachable, self.table, a)
                         for a, e in enumerate(self.effects)]
        #: the table's answers at the state last asked about (:meth:`StateView.at`), or ``None``
        self.view = StateView(self.table, self.evidence, monotone) if self.table is not None else None

    def _forget_reachable(self) -> None:
        self._reachable = None

    def fresh(self, actions: np.ndarray) -> None:
        """Refit the due fits among ``actions`` (what asking each of them for its condition would do)."""
        for a in actions[self.table.due[actions]].tolist():
            self.evidence[a].fitted()

    def reachable(self) -> int:
        """The features some action was seen to set (a known effect ``f := 1`` of an action that worked), as a bit mask."""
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
        success = bool(todo & ~(after ^ want))
        self.evidence[action].record(before, success)
        return success

    def condition(self, action: int) -> Condition:
        """The current best condition of ``action``."""
        ev = self.evidence[action]
        fit = ev._fit
        if fit is None or ev._pending > ev._total // 20:  # ActionEvidence.fitted's test, without the call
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
        """Whether each of ``actions``' current condition holds at ``state`` (:meth:`Condition.holds`), in order."""
        out = []
        evidence = self.evidence
        for a in actions:
            ev = evidence[a]
            fit = ev._fit
            if fit is None or ev._pending > ev._total // 20:
                fit = ev.fitted()
            c = fit[0]
            form = c.form
            if form == "all":
                out.append(state & c.on == c.on and not state & c.off)
            elif form == "any":
                out.append(bool(state & c.on) or bool(c.off & ~state))
            else:
                out.append(None if form == "unknown" else True)
        return out

    def key(self, action: int) -> tuple:
        """(action, form, literals) of ``action``'s current condition: equal keys, the same learned condition."""
        c = self.condition(action)
        return (action, c.form, c.literals)

    def edge(self, action: int) -> Condition:
        """The far edge of the best fit's version space (for an OR: every never-refuted literal, with credit)."""
        return self.evidence[action].fitted()[1]

    def uncertain(self, action: int, state: int) -> bool:
        """Whether the data leave open if ``action`` works at ``state``: the best fit and the far edge of its
        version space disagree there (for an OR: no chosen literal holds but another never-refuted one does),
        or nothing is known yet."""
        ev = self.evidence[action]
        best, bound = ev.fitted()
        if best.form == "unknown":
            return not ev.stale(state)
        return bound.holds(state) != best.holds(state)

    def open_at(self, action: int, state: int) -> bool:
        """Whether the samples leave open if ``action`` works at ``state`` (see :meth:`ActionEvidence.open_at`)."""
        return self.evidence[action].open_at(state)

    def refresh(self) -> None:
        """Refit every condition that has unseen samples or whose tie preference moved since its fit (so a saved
        and a loaded library decide alike)."""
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
