"""Optimistic plans: the shortest way to the goal if every untested action works wherever nothing
seen rules it out.

Training follows such plans in a share of its episodes (:mod:`.training`, ``goal_probes``). The
model is the learner's own evidence (named inputs, never the agent):

- an action that worked ``support`` times or more: its learned condition, as the goal route plans
  over (:func:`mep_ros.core.model_plan.planned_condition`);
- one that worked fewer times: its learned condition, and it still needs a test;
- one that never worked: it works where what it consumes is on (its presumed condition) and no
  failure rules the state out (:func:`untested_cost`: read monotonically, a failure at ``f``
  rules out every state with no feature on beyond ``f``, unless a literal "feature off" explains
  it; otherwise only ``f``); it needs a test, which costs more where fewer of its candidate
  parents are on.

:func:`probe_plan` searches over bitset states (weighted A*, the relaxed cost of
:mod:`mep_ros.core.relaxed` as the estimate) among the actions relevant to the goal, each
independent part of the goal apart, and returns the plan when it has an action that needs a test
(``None`` when the goal is planned over what is known). The caller walks it and re-plans when an
outcome differs from the plan's: a success raises the action's support, a failure rules out its
state, so the next plan differs. This is optimism in the face of uncertainty (as R-max reads it for
action models): the plan is right, or it yields the sample that corrects it.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

from ..model_plan import apply_effect, condition_terms, effect_masks, join_overlapping
from ..relaxed import estimate, reaches
from .preconditions import Preconditions

#: a literal: (feature index, value 0/1)
Literal = tuple[int, int]
#: most states one optimistic search expands before it gives up
MAX_EXPANSIONS = 5_000
#: weight of the estimate (:func:`mep_ros.core.relaxed.estimate`) against the cost so far: larger
#: searches less and finds plans a little longer than the cheapest
WEIGHT = 5
#: extra cost of testing a never-working action at a state its failures rule out only if its
#: condition is all positive literals (one literal "feature off" explains them): such a test comes
#: after every test no failure covers
NEGATIVE_COST = 3.0


def _settable(effects: Sequence[Sequence[Literal]]) -> int:
    """The features some action sets (turns on), a mask."""
    out = 0
    for eff in effects:
        for f, v in eff:
            if v:
                out |= 1 << f
    return out


def _relevant(
    conditions: Preconditions,
    effects: Sequence[Sequence[Literal]],
    goal_mask: int,
    settable: int,
) -> tuple[list[int], int]:
    """The actions that can change a feature the goal needs, closed backwards over what each action
    needs: the features of its learned condition, or, for one that never worked, what it consumes
    and its candidate parents (the features some action sets that were off at all its failures);
    and the features they change or surely read (learned conditions, what is consumed), a mask.
    ``settable``: :func:`_settable` of ``effects``."""
    need, touched, chosen, grew = goal_mask, goal_mask, set(), True
    while grew:
        grew = False
        for a, eff in enumerate(effects):
            if a in chosen or not any(need >> f & 1 for f, _ in eff):
                continue
            chosen.add(a)
            ev = conditions.evidence[a]
            if ev.worked:
                c = conditions.condition(a)
                firm = more = c.on | c.off
            else:
                firm = more = sum(1 << f for f, _ in ev.prior)
                more |= settable & ~ev.failed_on if ev.monotone else settable
            touched |= firm
            if more & ~need:
                need |= more
                grew = True
    for a in chosen:
        for f, _ in effects[a]:
            touched |= 1 << f
    return sorted(chosen), touched


#: an action in the search: (action, condition mask, condition values, what :func:`untested_cost`
#: reads of its failures (``None``: no failure, the step cost holds), monotone, set mask, clear
#: mask, step cost (with failures: its least, for the estimate))
Entry = tuple[int, int, int, object, bool, int, int, float]


def _entries(
    conditions: Preconditions,
    effects: Sequence[Sequence[Literal]],
    support: int,
    acts: Sequence[int],
    settable: int,
) -> tuple[dict[int, list[Entry]], list[Entry], set[int]]:
    """The search's actions among ``acts``, each under one feature its condition needs on (a state
    looks only at the groups of the features on there), the rest free; and the actions that need a
    test."""
    keyed: dict[int, list[Entry]] = {}
    free: list[Entry] = []
    tests: set[int] = set()
    for a in acts:
        eff = effects[a]
        if not eff:
            continue
        ev = conditions.evidence[a]
        set_m, clear_m = effect_masks(eff)
        avoid: object = None
        if ev.worked:
            c = conditions.condition(a)
            if c.form == "unknown":
                continue
            terms = condition_terms(c.form, c.literals)
            cost = 1.0
            if c.successes < support:
                tests.add(a)
                cost += math.log2((c.successes + c.failures + 2) / (c.successes + 1))
        else:
            prior = sum(1 << f for f, v in ev.prior if v)
            terms = [(prior, prior)]
            fails = [st for st, (_, k) in ev.counts.items() if k]
            tests.add(a)
            cost = 1.0 + math.log2(sum(k for _, k in ev.counts.values()) + 2)
            if fails and ev.monotone:
                # its candidate parents: features some action sets, off at all its failures
                cand = settable & ~ev.failed_on & ~(set_m | clear_m)
                avoid = (fails, cand, cand.bit_count(), cost)
            elif fails:
                avoid = (frozenset(fails), cost)
        for m, w in terms:
            entry = (a, m, w, avoid, ev.monotone, set_m, clear_m, cost)
            if w:
                keyed.setdefault((w & -w).bit_length() - 1, []).append(entry)
            else:
                free.append(entry)
    return keyed, free, tests


def probe_plan(
    conditions: Preconditions,
    effects: Sequence[Sequence[Literal]],
    state: int,
    goal: Sequence[Literal],
    support: int,
    max_expansions: int = MAX_EXPANSIONS,
) -> list[int] | None:
    """The optimistic plan from ``state`` to ``goal`` (see module docstring): the goal's
    independent parts (:func:`mep_ros.core.model_plan.join_overlapping` of what each literal's
    relevant actions touch) searched apart and joined; a part without a plan within
    ``max_expansions`` states is tried literal by literal, what has none left out; ``None`` when
    the goal holds, nothing has a plan, or the plan needs no test.

    Args:
        conditions: the learned preconditions (their evidence: successes, failures, presumed
            conditions).
        effects: per action its known effects ``(feature, value)``.
        state: the state to plan from.
        goal: the literals to reach.
        support: successes after which an action's learned condition needs no more tests.
        max_expansions: search limit.
    """
    mask = sum(1 << f for f, _ in goal)
    want = sum(v << f for f, v in goal)
    if state & mask == want:
        return None
    settable = _settable(effects)
    found = [_relevant(conditions, effects, 1 << f, settable) for f, _ in goal]
    parts = join_overlapping(goal, [t for _, t in found])
    out: list[int] = []
    tests: set[int] = set()
    rel = dict(zip(goal, (r for r, _ in found)))
    # a part without a plan is tried literal by literal (the literals' own searches are smaller)
    todo = [(part, True) for part in parts]
    while todo:
        part, whole = todo.pop(0)
        acts = sorted({a for lit in part for a in rel[lit]})
        keyed, free, needs_test = _entries(conditions, effects, support, acts, settable)
        # a joint search gets a fifth of the budget: its literals get theirs if it fails
        limit = max_expansions // 5 if whole and len(part) > 1 else max_expansions
        steps = _search(keyed, free, state, part, limit)
        if steps is None:
            if whole and len(part) > 1:
                todo[:0] = [([lit], False) for lit in part]
            continue  # no plan here: the others still teach
        for a in steps:
            state = apply_effect(state, effects[a])
        out += steps
        tests |= needs_test
    return out if any(a in tests for a in out) else None


def _search(
    keyed: dict[int, list[Entry]],
    free: list[Entry],
    state: int,
    goal: Sequence[Literal],
    max_expansions: int,
) -> list[int] | None:
    """Weighted A* of :func:`probe_plan` from ``state`` to ``goal`` over the entries, the relaxed
    cost (:func:`mep_ros.core.relaxed.estimate`) as the estimate; a state from which a goal literal
    is out of reach even relaxed is not searched."""
    mask = sum(1 << f for f, _ in goal)
    want = sum(v << f for f, v in goal)
    reach = reaches(
        [(e[2], e[5], e[6], e[7]) for group in (*keyed.values(), free) for e in group], goal
    )
    h0 = estimate(state, goal, reach)
    if h0 == math.inf:
        return None
    parent: dict[int, tuple[int, int]] = {state: (-1, -1)}
    cost_to = {state: 0.0}
    queue = [(WEIGHT * h0, 0.0, state)]
    done: set[int] = set()
    for _ in range(max_expansions):
        if not queue:
            return None
        _, g0, s = heapq.heappop(queue)
        if s in done or g0 > cost_to[s]:
            continue
        if s & mask == want:
            return _plan(parent, state, s)
        done.add(s)
        groups = [free]
        rest = s
        while rest:
            low = rest & -rest
            groups.append(keyed.get(low.bit_length() - 1, ()))
            rest ^= low
        for group in groups:
            for a, m, w, avoid, mono, set_m, clear_m, cost in group:
                if s & m != w:
                    continue
                t = (s | set_m) & ~clear_m
                g = g0 + cost
                if t == s or g >= cost_to.get(t, math.inf):
                    continue
                if avoid is not None:
                    g = g0 + untested_cost(s, avoid, mono)
                    if g >= cost_to.get(t, math.inf):
                        continue
                h = estimate(t, goal, reach)
                if h == math.inf:
                    continue
                parent[t] = (s, a)
                cost_to[t] = g
                heapq.heappush(queue, (g + WEIGHT * h, g, t))
    return None


def untested_cost(state: int, avoid: tuple, monotone: bool) -> float:
    """The cost of testing a never-working action at ``state`` given its failures: ``inf`` where
    they rule it out, else its step cost (``1 + log2(tries + 2)``) plus the surprisal of a success
    here.

    Monotone (``avoid`` = (failures, candidate parents, their count, step cost)): the failures say
    its condition needs more features on than it consumes, presumed among its candidate parents
    (off at every failure); with ``n`` of the ``|C|`` candidates on here the surprisal is
    ``log2((1 + |C|) / (1 + n))`` (0 with all of them on). A state with no feature beyond a
    failure's (covered) is ruled out unless a literal "feature off" explains every failure that
    covers it (a feature on at each of them, off here: a negative precondition); such a test costs
    :data:`NEGATIVE_COST` more. Otherwise (``avoid`` = (failure states, step cost)): ruled out at a
    failure state."""
    if not monotone:
        fails, cost = avoid
        return math.inf if state in fails else cost
    fails, cand, n_cand, cost = avoid
    common = -1
    for st in fails:
        if state & ~st == 0:
            common &= st & ~state
            if not common:
                return math.inf
    cost += math.log2((1 + n_cand) / (1 + (state & cand).bit_count()))
    return cost if common == -1 else cost + NEGATIVE_COST


def _plan(parent: dict[int, tuple[int, int]], start: int, end: int) -> list[int]:
    """The plan from ``start`` ending at ``end``."""
    steps = []
    t = end
    while t != start:
        t, a = parent[t]
        steps.append(a)
    steps.reverse()
    return steps
