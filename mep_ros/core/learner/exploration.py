"""Exploration that spends each training step on what is still unknown: which primitive a random step tries.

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

- :func:`goal_test`: before any other decision, an action the world's goal may need (see
  :func:`goal_chain`; late in training it also names the producers of a never-working goal
  action's :func:`candidate_parents`) whose outcome this state leaves open: its learned condition
  holds but the samples do not settle it, or features new to it are on (off at all its failures)
  and it never worked or its learned condition says no here.

They return ``None`` when they have nothing to offer, and the caller falls back to the uniform
choice (the paper's exploration, as we read it). See ``docs/learner.md`` for what each measured.
"""

from __future__ import annotations

import random
from collections.abc import Collection, Iterable, Mapping, Sequence

from .preconditions import Preconditions
from .skills import Effect, holds


def informative(state: int, known: Sequence[tuple[int, int]]) -> list[int]:
    """The actions with a known effect that does not hold at ``state`` (only their outcome carries information).

    Args:
        state: the current bitset state.
        known: per action, (mask of its known-effect features, their known values as bits).
    """
    return [a for a, (mask, want) in enumerate(known) if mask & (state ^ want)]


def choose_primitive(rng: random.Random, state: int, known: Sequence[tuple[int, int]],
                     conditions: Preconditions | None, prefer_working: float = 0.0) -> int | None:
    """The primitive a random training step tries at ``state`` (see module docstring); ``None``: no preference.

    Args:
        rng: the learner's random generator (two draws per call at most).
        state: the current state.
        known: per action, (known-effect mask, known values), as in :func:`informative`.
        conditions: the learned preconditions (``None``: conditions are not learned; then only the
            no-op filter applies).
        prefer_working: chance of choosing among the actions known to work here when there are
            both those and open ones (0: open ones first, always).
    """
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


def frontier(rng: random.Random, state: int, known: Sequence[tuple[int, int]], conditions: Preconditions,
             producers: Mapping[Effect, Sequence[int]],
             actions: Sequence[int] | None = None, avoid: Collection[Effect] = (),
             worked: bool = False, batch: int = 0) -> tuple[int | None, Effect | None]:
    """A test of an action that never worked yet: ``(action, None)`` to try it now, ``(None, effect)`` to reach first.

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
        avoid: effects never proposed to reach first (the skills being executed: they wait on this one).
        worked: count actions that worked before as well (their failures are read the same way).
        batch: before a test, reach features new to the action (off at all its failures) that one known-working
            step sets, until ``batch`` of them are on: one failure then rules out all of them at once.
    """
    pool = informative(state, known)
    if actions is not None:
        keep = set(actions)
        pool = [a for a in pool if a in keep]
    ev = conditions.evidence
    frontier_actions = [a for a in pool if (worked or not ev[a].worked) and any(k for _, k in ev[a].counts.values())]
    if not frontier_actions:
        return None, None
    # first pass, cheap: an action no failure state covers (any() stops at the first cover)
    testable = [a for a in frontier_actions
                if not any(k and not (state & ~st) for st, (_, k) in ev[a].counts.items())]
    if testable:
        a = testable[rng.randrange(len(testable))]
        if batch > 0 and not ev[a].worked and ev[a].monotone and ev[a].new_features(state) < batch:
            seen = ev[a].failed_on
            cheap = [(f, v) for (f, v), acts in producers.items()
                     if v == 1 and not (state >> f) & 1 and not (seen >> f) & 1 and (f, v) not in avoid
                     and not known[a][0] >> f & 1
                     and any(ev[p].worked and conditions.condition(p).holds(state) for p in acts)]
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


def goal_chain(state: int, goal: Sequence[Effect], producers: Mapping[Effect, Sequence[int]],
               conditions: Preconditions, depth: int, untried_parents: bool = False) -> list[int]:
    """The actions that reaching ``goal`` from ``state`` may need by the learned model, nearest first.

    Level 0 is the producers of the unmet goal effects; level k + 1 the producers of the positive
    literals of level k's learned conditions that do not hold at ``state``. With ``untried_parents``,
    a goal producer that never worked (its condition unknown) brings in the producers of its candidate
    parents: the features off here and off at every one of its failures (read monotonically, one of
    them must be on for it to work), so the goal tests reach for the part of the world it needs.

    Args:
        state: the current state.
        goal: the goal's unit effects.
        producers: effect -> the actions whose known effect sets it.
        conditions: the learned preconditions.
        depth: levels below the goal's producers.
        untried_parents: level 1 also takes a never-working goal producer's candidate parents (see above).
    """
    seen: set[int] = set()

    def producers_of(effects: Iterable[Effect]) -> list[int]:
        """The producers of ``effects`` not in the chain yet, in order."""
        out = []
        for e in effects:
            for a in producers.get(e, ()):
                if a not in seen:
                    seen.add(a)
                    out.append(a)
        return out

    layer = producers_of(e for e in goal if not holds(state, e))
    chain = list(layer)
    for level in range(depth):
        unmet = []
        listed = state  # the features already in unmet (or on): a repeated effect brings no new producer
        for a, c in zip(layer, conditions.conditions(layer)):
            if c.form in ("all", "any"):
                for f, v in c.literals:
                    if v == 1 and not (listed >> f) & 1:
                        listed |= 1 << f
                        unmet.append((f, 1))
            elif untried_parents and level == 0 and c.form == "unknown":
                for e in candidate_parents(conditions, a, state):
                    if not (listed >> e[0]) & 1:
                        listed |= 1 << e[0]
                        unmet.append(e)
        layer = producers_of(unmet)
        if not layer:
            break
        chain += layer
    return chain


def candidate_parents(conditions: Preconditions, action: int, state: int) -> list[Effect]:
    """The features a never-working ``action`` may need: off at ``state``, off at every one of its failures and
    not its own effects (``[]`` when it worked, was never tried, or its failures are not read monotonically).

    Args:
        conditions: the learned preconditions (the action's samples).
        action: the action.
        state: the current state.
    """
    ev = conditions.evidence[action]
    if not ev.monotone or ev.worked or not ev.counts:
        return []
    own = sum(1 << f for f, _ in conditions.effects[action])
    never = ~(ev.failed_on | state | own)
    return [(f, 1) for f in range(conditions.n_features) if (never >> f) & 1]


def goal_test(rng: random.Random, state: int, chain: Sequence[int], conditions: Preconditions,
              batch: int) -> int | None:
    """An action of the goal's chain to run at ``state`` now, or ``None`` (see module docstring).

    One whose learned condition holds here while its samples leave the outcome open (``open_at``: a
    condition learned from one or two successes; it moves the state towards the goal, and its outcome
    checks the condition), or one this state can teach about otherwise: at least ``batch`` features
    new to it are on (one outcome then speaks for all of them), and it never worked while its presumed
    condition (if any) does not fail here, or its learned condition says no here (a success would
    show another parent). An action known to work here is not run for its own sake: that would
    rehearse the plan instead of learning (the demo robot cells lost 5-9 of 50 runs to it).

    Args:
        rng: the learner's random generator (one draw when there is a choice).
        state: the current state.
        chain: the goal's chain (:func:`goal_chain`).
        conditions: the learned preconditions.
        batch: fewest new features (at least 1).
    """
    tests = []
    evidence, need = conditions.evidence, max(1, batch)
    for a, verdict in zip(chain, conditions.holds_at(chain, state)):  # verdict None: not known yet
        ev = evidence[a]
        if ev.worked and verdict:
            if ev.open_at(state):
                tests.append(a)
        elif ev.monotone and (state & ~ev.failed_on).bit_count() >= need and (  # ev.new_features(state), inline
                verdict is False if ev.worked else verdict is not False):
            tests.append(a)
    if not tests:
        return None
    return tests[0] if len(tests) == 1 else tests[rng.randrange(len(tests))]
