"""Goal tests: before each training decision, an action the goal may need, run where its outcome teaches something.

:func:`goal_chain` names the actions that reaching the world's goal may need by the learned
model, nearest first (late in training it also takes the producers of a never-working goal
action's :func:`candidate_parents`); :func:`goal_test` picks one of them whose outcome this state
leaves open: its learned condition holds but the samples do not settle it, or features new to it
are on (off at all its failures) and it never worked or its learned condition says no here.
:func:`goal_step` is both at once, as the training loop asks it every decision.

The chain can hold nearly every action of a large world, so both work on arrays of action indices
over :class:`~.condition_table.ConditionTable` (the fits asked for are refitted first, as asking
each action for its condition would: :meth:`~.preconditions.Preconditions.fresh`); only an action
that worked and whose condition holds may need its samples read one by one (``open_at``).
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence

import numpy as np

from .condition_table import ALL, UNKNOWN
from .preconditions import Preconditions
from .skills import Effect, holds


class ProducerIndex:
    """Per feature ``f``, the producers of ``(f, 1)`` in their order, as one flat array (CSR).

    Args:
        producers: effect -> the actions whose known effect sets it.
        n_features: the world's feature count.
        n_actions: the world's action count.
    """

    def __init__(self, producers: Mapping[Effect, Sequence[int]], n_features: int, n_actions: int) -> None:
        lists = [list(producers.get((f, 1), ())) for f in range(n_features)]
        self.ptr = np.zeros(n_features + 1, dtype=np.int64)
        self.ptr[1:] = np.cumsum([len(x) for x in lists])
        self.flat = np.array([a for x in lists for a in x], dtype=np.int64)
        #: actions listed more than once (under several effects): only they can repeat in :meth:`of`
        self.multi = np.bincount(self.flat, minlength=n_actions) > 1

    def of(self, feats: np.ndarray) -> np.ndarray:
        """The producers of ``(f, 1)`` for each ``f`` of ``feats``, in order (repeats kept)."""
        starts = self.ptr[feats]
        lens = self.ptr[feats + 1] - starts
        total = int(lens.sum())
        if not total:
            return self.flat[:0]
        ends = np.cumsum(lens)
        return self.flat[np.repeat(starts - (ends - lens), lens) + np.arange(total)]


def _first(seq: np.ndarray) -> np.ndarray:
    """The distinct values of ``seq`` in the order they first occur."""
    if len(seq) < 2:
        return seq
    _, first = np.unique(seq, return_index=True)
    return seq[np.sort(first)]


def _index(conditions: Preconditions, producers: Mapping[Effect, Sequence[int]]) -> ProducerIndex:
    """The producer index of ``producers``, kept on the conditions' table while the mapping is the same object."""
    table = conditions.table
    cached = getattr(table, "producer_index", None)
    if cached is None or cached[0] is not producers:
        cached = table.producer_index = (producers, ProducerIndex(producers, conditions.n_features,
                                                                  len(conditions.evidence)))
    return cached[1]


def chain_array(state: int, goal: Sequence[Effect], producers: Mapping[Effect, Sequence[int]],
                conditions: Preconditions, depth: int, untried_parents: bool = False) -> np.ndarray:
    """:func:`goal_chain` as an array of action indices, every fit in it fresh."""
    n = len(conditions.evidence)
    seen = np.zeros(n, dtype=bool)
    first = []
    for e in goal:
        if not holds(state, e):
            for a in producers.get(e, ()):
                if not seen[a]:
                    seen[a] = True
                    first.append(a)
    layer = np.array(first, dtype=np.int64)
    parts = [layer]
    table = conditions.table
    index = _index(conditions, producers)
    nbytes = max(1, (conditions.n_features + 7) // 8)
    off = np.unpackbits(np.frombuffer(state.to_bytes(nbytes, "little"), dtype=np.uint8),
                        bitorder="little")[: conditions.n_features] == 0
    for level in range(depth):
        if not len(layer):
            break
        conditions.fresh(layer)
        if untried_parents and level == 0:
            feats = np.concatenate([_level0_features(conditions, int(a), state) for a in layer])
        else:
            feats = table.pos[layer].ravel()
            feats = feats[feats >= 0]
        feats = _first(feats[off[feats]])
        layer = index.of(feats)
        layer = layer[~seen[layer]]
        if index.multi[layer].any():
            layer = _first(layer)
        seen[layer] = True
        parts.append(layer)
    chain = np.concatenate(parts)
    conditions.fresh(chain)
    return chain


def _level0_features(conditions: Preconditions, a: int, state: int) -> np.ndarray:
    """The features a goal producer's condition names (its positive literals), or, when it never worked, its
    candidate parents (ascending)."""
    table = conditions.table
    form = table.form[a]
    if form == UNKNOWN:
        return _parent_features(conditions, a, state)
    row = table.pos[a]
    return row[row >= 0]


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
    return chain_array(state, goal, producers, conditions, depth, untried_parents).tolist()


def candidate_parents(conditions: Preconditions, action: int, state: int) -> list[Effect]:
    """The features a never-working ``action`` may need: off at ``state``, off at every one of its failures and
    not its own effects (``[]`` when it worked, was never tried, or its failures are not read monotonically).

    Args:
        conditions: the learned preconditions (the action's samples).
        action: the action.
        state: the current state.
    """
    return [(f, 1) for f in _parent_features(conditions, action, state).tolist()]


def _parent_features(conditions: Preconditions, action: int, state: int) -> np.ndarray:
    """:func:`candidate_parents`' features, ascending."""
    ev = conditions.evidence[action]
    if not ev.monotone or ev.worked or not ev.counts:
        return np.zeros(0, dtype=np.int64)
    own = sum(1 << f for f, _ in conditions.effects[action])
    never = ~(ev.failed_on | state | own) & ((1 << conditions.n_features) - 1)
    nbytes = max(1, (conditions.n_features + 7) // 8)
    return np.flatnonzero(np.unpackbits(np.frombuffer(never.to_bytes(nbytes, "little"), dtype=np.uint8),
                                        bitorder="little"))


def open_mask(conditions: Preconditions, actions: np.ndarray, state: int) -> np.ndarray:
    """:meth:`~.preconditions.ActionEvidence.open_at` of each of ``actions`` (fits fresh), as a boolean array."""
    table = conditions.table
    s = table.state(state)
    out = np.zeros(len(actions), dtype=bool)
    form = table.form[actions]
    unknown = (form == UNKNOWN) | ~table.succ[actions]
    if unknown.any():  # open unless stale: never worked and nothing new to it here
        idx = actions[unknown]
        stale = ~table.worked[idx] & (table.new_features(idx, s) == 0) if conditions.monotone else False
        out[unknown] = ~stale
    known = ~unknown
    if known.any():
        idx = actions[known]
        bound = table.bound_holds(idx, s)
        conj = form[known] == ALL
        res = np.where(conj, False, bound != table.verdicts(idx, s))
        hard = np.flatnonzero(conj & (bound != 1))
        if len(hard):  # an AND whose far edge does not hold here: its failures decide
            evidence = conditions.evidence
            for i, a in zip(hard.tolist(), idx[hard].tolist()):
                res[i] = evidence[a].open_at(state)
        out[known] = res
    return out


def tests_array(state: int, chain: np.ndarray, conditions: Preconditions, batch: int) -> np.ndarray:
    """The actions of ``chain`` :func:`goal_test` may pick at ``state``, in chain order."""
    if not len(chain):
        return chain
    conditions.fresh(chain)
    table = conditions.table
    s = table.state(state)
    verdict = table.verdicts(chain, s)
    worked = table.worked[chain]
    sure = worked & (verdict == 1)  # worked and holds here: a test while the samples leave it open
    test = np.zeros(len(chain), dtype=bool)
    if sure.any():
        test[sure] = open_mask(conditions, chain[sure], state)
    if conditions.monotone:  # features new to it: never worked and not presumed to fail, or learned to fail
        new = table.new_features(chain, s) >= max(1, batch)
        test |= ~sure & new & np.where(worked, verdict == 0, verdict != 0)
    return chain[test]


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
    tests = tests_array(state, np.asarray(chain, dtype=np.int64), conditions, batch)
    if not len(tests):
        return None
    return int(tests[0] if len(tests) == 1 else tests[rng.randrange(len(tests))])


def goal_step(rng: random.Random, state: int, goal: Sequence[Effect], producers: Mapping[Effect, Sequence[int]],
              conditions: Preconditions, depth: int, untried_parents: bool, batch: int) -> int | None:
    """:func:`goal_test` over :func:`goal_chain` (what a training decision asks first)."""
    chain = chain_array(state, goal, producers, conditions, depth, untried_parents)
    tests = tests_array(state, chain, conditions, batch)
    if not len(tests):
        return None
    return int(tests[0] if len(tests) == 1 else tests[rng.randrange(len(tests))])
