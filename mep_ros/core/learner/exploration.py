"""Exploration that spends each training step on what is still unknown: which primitive a random
step tries.

The training loop (:mod:`.training`) asks at every random decision, and this module answers from
the learner's own evidence (named inputs, never the agent):

- :func:`frontier`: an action that never worked yet (its condition is unknown), tried only at a
  state that no recorded failure rules out; when every such state is ruled out, the effect to
  reach first (the learned model's next step towards a state where the question can be asked).
- :func:`choose_primitive`: otherwise, never an action whose known effects all hold already (its
  outcome is dropped as uninformative), never one whose learned condition is *known* to fail
  here; with chance ``prefer_working`` among those known to work (they move the state on, and a
  test at a richer state says more: a failure there rules out more features, a success is
  likelier), else among the actions whose outcome the data leave open at this state.

Before any of these, the training loop runs a goal test (:mod:`.goal_tests`).

They return ``None`` when they have nothing to offer, and the caller falls back to the uniform
choice (the paper's exploration, as we read it). See ``docs/learner.md`` for what each measured.
"""

from __future__ import annotations

import random
from collections.abc import Collection, Mapping, Sequence

import numpy as np

from .preconditions import Preconditions
from .skills import Effect


def informative(state: int, known: Sequence[tuple[int, int]]) -> list[int]:
    """The actions with a known effect that does not hold at ``state`` (only their outcome carries
    information).

    Args:
        state: the current bitset state.
        known: per action, (mask of its known-effect features, their known values as bits).
    """
    return [a for a, (mask, want) in enumerate(known) if mask & (state ^ want)]


def choose_primitive(
    rng: random.Random,
    state: int,
    known: Sequence[tuple[int, int]],
    conditions: Preconditions | None,
    prefer_working: float = 0.0,
) -> int | None:
    """The primitive a random training step tries at ``state`` (see module docstring); ``None``: no
    preference.

    Args:
        rng: the learner's random generator (two draws per call at most).
        state: the current state.
        known: per action, (known-effect mask, known values), as in :func:`informative`.
        conditions: the learned preconditions (``None``: conditions are not learned; then only the
            no-op filter applies).
        prefer_working: chance of choosing among the actions known to work here when there are
            both those and open ones (0: open ones first, always).
    """
    if conditions is None or conditions.view is None:
        return _choose_loops(rng, state, known, conditions, prefer_working)
    # the conditions' view knows the same effects as ``known`` (both are the world interface's)
    cands = np.flatnonzero(conditions.view.at(state).informative)
    if not len(cands):
        return None
    conditions.fresh(cands)
    view = conditions.view.at(state)
    unsure_at = view.opened(cands)
    unsure = cands[unsure_at]
    works = cands[~unsure_at & (view.verdict[cands] == 1)]
    if len(works) and len(unsure) and prefer_working > 0 and rng.random() < prefer_working:
        pool = works
    else:
        pool = unsure if len(unsure) else works
    if not len(pool):
        return None
    return int(pool[rng.randrange(len(pool))])


def _choose_loops(
    rng: random.Random,
    state: int,
    known: Sequence[tuple[int, int]],
    conditions: Preconditions | None,
    prefer_working: float,
) -> int | None:
    """:func:`choose_primitive` as a loop over the actions (a small world's, or without learned
    conditions)."""
    cands = informative(state, known)
    if not cands:
        return None
    if conditions is None:
        return cands[rng.randrange(len(cands))]
    unsure: list[int] = []
    works: list[int] = []
    for a in cands:
        if conditions.open_at(a, state):
            unsure.append(a)
        elif conditions.condition(a).holds(state):
            works.append(a)
    if works and unsure and prefer_working > 0 and rng.random() < prefer_working:
        pool = works
    else:
        pool = unsure or works
    if not pool:
        return None
    return pool[rng.randrange(len(pool))]


def frontier(
    rng: random.Random,
    state: int,
    known: Sequence[tuple[int, int]],
    conditions: Preconditions,
    producers: Mapping[Effect, Sequence[int]],
    actions: Sequence[int] | None = None,
    avoid: Collection[Effect] = (),
    worked: bool = False,
    batch: int = 0,
) -> tuple[int | None, Effect | None]:
    """A test of an action that never worked yet: ``(action, None)`` to try it now, ``(None,
    effect)`` to reach first.

    The frontier is the actions whose known effect does not hold, that failed at least once and
    never worked (their condition is unknown). Read as a conjunction of features that must be on,
    a failure at ``f`` says that every state with no feature on beyond ``f``'s fails too; so an
    action is worth trying at ``state`` only when no failure state covers it. When each frontier
    action is covered, the learned model names the next step: the feature that is off here and in
    most of the covering failures, among those some action with a learned condition sets (so the
    skill of it can reach it). ``(None, None)``: nothing to test.

    Args:
        rng: the learner's random generator.
        state: the current state.
        known: per action, (known-effect mask, known values).
        conditions: the learned preconditions (their samples are the failures).
        producers: effect -> the actions whose known effect sets it.
        actions: only these actions count as the frontier (default: every action).
        avoid: effects never proposed to reach first (the skills being executed: they wait on this
        one). worked: count actions that worked before as well (their failures are read the same
        way). batch: before a test, reach features new to the action (off at all its failures) that
        one known-working
            step sets, until ``batch`` of them are on: one failure then rules out all of them at
            once.
    """
    if actions is None:
        pool = informative(state, known)
    else:
        pool = [a for a in sorted(set(actions)) if known[a][0] & (state ^ known[a][1])]
    ev = conditions.evidence
    frontier_actions = [
        a for a in pool if (worked or not ev[a].worked) and any(k for _, k in ev[a].counts.values())
    ]
    if not frontier_actions:
        return None, None
    # first pass, cheap: an action no failure state covers (any() stops at the first cover)
    testable = [
        a
        for a in frontier_actions
        if not any(k and not (state & ~st) for st, (_, k) in ev[a].counts.items())
    ]
    if testable:
        a = testable[rng.randrange(len(testable))]
        if batch > 0 and not ev[a].worked and ev[a].monotone and ev[a].new_features(state) < batch:
            seen = ev[a].failed_on
            cheap = [
                (f, v)
                for (f, v), acts in producers.items()
                if v == 1
                and not (state >> f) & 1
                and not (seen >> f) & 1
                and (f, v) not in avoid
                and not known[a][0] >> f & 1
                and any(ev[p].worked and conditions.condition(p).holds(state) for p in acts)
            ]
            if cheap:
                return None, cheap[rng.randrange(len(cheap))]
        return a, None
    reachable = 0
    for (f, v), acts in producers.items():
        if v == 1 and (f, v) not in avoid and any(ev[a].worked for a in acts):
            reachable |= 1 << f
    steps: dict[Effect, float] = {}
    for a in frontier_actions:
        covering = [st for st, (_, k) in ev[a].counts.items() if k and not (state & ~st)]
        off = reachable & ~state & ~known[a][0]
        if not off:
            continue
        tally: dict[int, int] = {}
        f = 0
        while off >> f:
            if (off >> f) & 1:
                n = sum(1 for st in covering if not (st >> f) & 1)
                if n:
                    tally[f] = n
            f += 1
        if tally:
            top_n = max(tally.values())
            ties = [g for g, n in tally.items() if n == top_n]
            g = ties[rng.randrange(len(ties))]
            steps[(g, 1)] = steps.get((g, 1), 0.0) + top_n / len(covering)
    if steps:
        effs = sorted(steps)
        top = max(steps.values())
        cands = [e for e in effs if steps[e] >= top - 1e-12]
        return None, cands[rng.randrange(len(cands))]
    return None, None
