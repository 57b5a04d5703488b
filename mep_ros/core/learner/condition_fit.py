"""Condition fitting: the smallest conjunction or disjunction of literals that explains an action's
outcomes.

From the distinct start states of an action (with their success and failure counts)
:func:`fit_condition` fits, by greedy set cover,

- the smallest AND of literals that holds in (nearly) all success states and is violated by the
  failure states, and
- the smallest OR of literals that holds in (nearly) no failure state and covers the success
  states,

and keeps the better fit (errors plus half an error per literal; "none" when the action never
failed). The positive literals of the features the action consumes that held in (nearly) every
success (``consumed``; STRIPS: an action deletes only what it requires) start the AND's cover and
cost nothing: they are presumed, so an OR of features that merely co-occurred with the successes
(where depot's crate2 was while crate1 got lifted) does not outbid the consumed literals.

Where literals explain the samples equally (a condition from one success: every feature
on there and at no failure does), positive ones win, among them first those of the features the
action consumes (``consumed``: STRIPS deletes only what it requires), then those in ``prefer`` (the
learner passes the features some action was seen to set), so the condition names
what the learner can reach rather than a feature that only noise turned on. A literal is
``(feature, value)``, so ``value == 0`` (a feature that must be off) is as expressible as
``value == 1``. ``noise`` is the share of contrary samples a literal may have and still be a
candidate, so a few noise-flipped outcomes do not hide the true condition. :class:`Condition` is a
fit with its evidence; the samples themselves live in :mod:`.preconditions`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: Condition forms: all literals (AND), any literal (OR), no condition, not known yet.
FORMS = ("all", "any", "none", "unknown")
#: A literal: (feature index, required value 0/1).
Literal = tuple[int, int]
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
    #: per literal (for the far edge of an OR's version space): its share of the credit for the
    #: successes, each success split evenly among the never-refuted literals that held there (1.0 =
    #: the most credited)
    credit: tuple[float, ...] = ()
    #: the features of the literals that must be on, and of those that must be off, as bit masks
    #: (for holds)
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
    bits = np.unpackbits(
        np.frombuffer(buf, dtype=np.uint8).reshape(len(states), nbytes), axis=1, bitorder="little"
    )
    return bits[:, :n_features].astype(np.float64)


def _greedy(
    cover: np.ndarray,
    weights: np.ndarray,
    cand: np.ndarray,
    penalty: np.ndarray,
    max_literals: int,
    bonus: np.ndarray,
) -> list[int]:
    """Greedy set cover: columns of ``cover`` (which rows a literal covers) until no gain is
    left."""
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


def _prune(
    chosen: list[int],
    lit: np.ndarray,
    ws: np.ndarray,
    wf: np.ndarray,
    conj: bool,
    fixed: Sequence[int] = (),
) -> list[int]:
    """Backward elimination after the greedy cover: drop a literal while that lowers errors +
    LITERAL_COST per literal.

    Greedy set cover can pick a literal that is merely correlated with the true parents early (it
    excluded the most failures), and then the true parent too; the first one is redundant
    afterwards. ``fixed`` literals stay (and cost nothing).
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
        trials = [
            (score(chosen[:i] + chosen[i + 1 :]), i)
            for i in range(len(chosen))
            if chosen[i] not in fixed
        ]
        if not trials:
            break
        sc, i = min(trials)
        if sc >= best - 1e-9:
            break
        best = sc
        del chosen[i]
    return chosen


def fit_condition(
    states: Sequence[int],
    succ: Sequence[float],
    fail: Sequence[float],
    n_features: int,
    noise: float = 0.2,
    max_literals: int = 8,
    prune: bool = True,
    prefer: int = 0,
    consumed: int = 0,
) -> tuple[Condition, Condition]:
    """The best condition for the samples, and the far edge of its version space (see below).

    Args:
        states: distinct start states.
        succ: per state, how often the action succeeded there.
        fail: per state, how often it failed there.
        n_features: number of features.
        noise: share of contrary samples a candidate literal may have.
        max_literals: most literals of a fitted condition.
        prune: drop redundant literals of the greedy cover (:func:`_prune`).
        prefer: bit mask of features whose positive literal wins a tie over another positive
        literal.
        consumed: bit mask of the features the action consumes (a known effect ``f := 0``): their
        positive literals win a tie before ``prefer``'s (STRIPS: del(a) <= pre(a)).
    """
    ws = np.asarray(succ, dtype=float)
    wf = np.asarray(fail, dtype=float)
    ns, nf = float(ws.sum()), float(wf.sum())
    if ns <= 0 or not len(states):
        c = Condition("unknown", (), int(ns), int(nf), 0)
        return c, c
    x = _rows(states, n_features)
    # column f: feature f == 1; column F + f: feature f == 0
    lit = np.concatenate([x, 1.0 - x], axis=1)
    names = [(f, 1) for f in range(n_features)] + [(f, 0) for f in range(n_features)]
    consumed_row = _rows([consumed], n_features)[0]
    # ties: positive literals first, among them the preferred features'
    bonus = np.concatenate(
        [1e-6 + 1e-6 * _rows([prefer], n_features)[0] + 1e-3 * consumed_row, np.zeros(n_features)]
    )
    sat_s = ws @ lit
    sat_f = wf @ lit
    # each fit with how many of its literals are presumed (they cost nothing in the score)
    fits = [(Condition("none", (), int(ns), int(nf), round(nf)), 0)]
    # AND: candidates hold in (nearly) every success; each chosen literal excludes failures. The
    # consumed features that held there are presumed (STRIPS: del(a) <= pre(a)): they start the
    # cover and cost nothing in the score, so a coincidental OR does not outbid them
    cand = sat_s >= (1.0 - noise) * ns - 1e-9
    free = [int(i) for i in np.flatnonzero(cand[:n_features] & (consumed_row > 0))]
    left = wf * lit[:, free].min(axis=1) if free else wf
    chosen = free + _greedy(1.0 - lit, left, cand, ns - sat_s, max_literals, bonus)
    if chosen and prune:
        chosen = _prune(chosen, lit, ws, wf, True, free)
    if chosen:
        all_sat = lit[:, chosen].min(axis=1)
        err = float(ws @ (1.0 - all_sat) + wf @ all_sat)
        c = Condition("all", tuple(names[i] for i in chosen), int(ns), int(nf), round(err))
        fits.append((c, len(free)))
    # OR: candidates hold in (nearly) no failure; each chosen literal covers successes
    cand = sat_f <= noise * nf + 1e-9
    # each success is split among the candidates that held there, so a literal seen in sparse
    # successes (where little else could explain them) outranks one that is merely on in most rich
    # states
    w_or = ws / np.maximum(lit[:, cand].sum(axis=1), 1.0)
    chosen = _greedy(lit, w_or, cand, sat_f * (w_or.sum() / max(ns, 1e-12)), max_literals, bonus)
    if len(chosen) >= 3 and prune:
        chosen = _prune(chosen, lit, ws, wf, False)
    if len(chosen) >= 2:
        any_sat = lit[:, chosen].max(axis=1)
        err = float(wf @ any_sat + ws @ (1.0 - any_sat))
        fits.append(
            (Condition("any", tuple(names[i] for i in chosen), int(ns), int(nf), round(err)), 0)
        )
    order = {"none": 0, "all": 1, "any": 2}
    best = min(
        fits,
        key=lambda ck: (
            ck[0].score - LITERAL_COST * ck[1],
            len(ck[0].literals) - ck[1],
            order[ck[0].form],
        ),
    )[0]
    # the far edge of the version space of the best's form: for an OR, every literal that never
    # holds in a failure and holds in some success (any of them might be a parent); for an AND,
    # every literal that holds in (nearly) all successes. Where this edge and the best fit disagree,
    # a sample separates them.
    if best.form == "any":
        edge = np.flatnonzero((sat_f <= noise * nf + 1e-9) & (sat_s > 0))
        held = lit[:, edge]
        share = ws / np.maximum(held.sum(axis=1), 1.0)
        credit = share @ held
        credit = credit / max(float(credit.max()), 1e-12)
        bound = Condition(
            "any",
            tuple(names[i] for i in edge),
            int(ns),
            int(nf),
            0,
            tuple(float(c) for c in credit),
        )
    elif best.form == "all":
        edge = np.flatnonzero(sat_s >= (1.0 - noise) * ns - 1e-9)
        bound = Condition("all", tuple(names[i] for i in edge), int(ns), int(nf), 0)
    else:
        bound = best
    return best, bound
