"""The goal's chain: the actions that reaching the world's goal may need by the learned model.

:func:`goal_chain` lists them nearest first: the producers of the unmet goal effects, then the
producers of the positive literals of their learned conditions that do not hold, and so on
(late in training also the producers of a never-working goal action's :func:`candidate_parents`).
In a large world the chain holds nearly every action, so :func:`chain_array` builds it as arrays
of action indices, refits exactly the fits the loops would ask for, and at the same state again
takes over each level whose members above did not change; a small world keeps the loops.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from .preconditions import Preconditions
from .skills import Effect, holds


class ProducerIndex:
    """Per feature ``f``, the producers of ``(f, 1)`` in their order, as one flat array (CSR).

    Args:
        producers: effect -> the actions whose known effect sets it.
        n_features: the world's feature count.
        n_actions: the world's action count.
    """

    def __init__(
        self, producers: Mapping[Effect, Sequence[int]], n_features: int, n_actions: int
    ) -> None:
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
    """The producer index of ``producers``, kept on the conditions' table while the mapping is the
    same object."""
    table = conditions.table
    cached = getattr(table, "producer_index", None)
    if cached is None or cached[0] is not producers:
        cached = table.producer_index = (
            producers,
            ProducerIndex(producers, conditions.n_features, len(conditions.evidence)),
        )
    return cached[1]


class _Chain:
    """The goal chain as last built: the call it answered, its levels, and each action's level (-1:
    none)."""

    __slots__ = ("chain", "key", "level_of", "levels", "producers")

    def __init__(
        self, key: tuple, producers: Mapping, levels: list[np.ndarray], level_of: np.ndarray
    ) -> None:
        self.key, self.producers, self.levels, self.level_of = key, producers, levels, level_of
        self.chain = np.concatenate(levels)


def chain_array(
    state: int,
    goal: Sequence[Effect],
    producers: Mapping[Effect, Sequence[int]],
    conditions: Preconditions,
    depth: int,
    untried_parents: bool = False,
) -> np.ndarray:
    """:func:`goal_chain` as an array of action indices, every fit in it fresh.

    Level k + 1 follows from level k's members and what the chain reads of them (their positive
    literals; level 0's candidate parents too), so when the call repeats the last one (the same
    state) a level is taken over while no member of the level above changed in that
    (:attr:`.ConditionTable.shaped`, ``lived``).
    """
    table = conditions.table
    key = (state, bool(untried_parents), depth, tuple(goal))
    last = getattr(table, "goal_chain", None)
    if (
        last is None
        or last.key != key
        or last.producers is not producers
        or table.overflow["chain"]
    ):
        last = None
    table.overflow["chain"] = False
    if last is not None:
        levels, level_of = last.levels, last.level_of
    else:
        first: list[int] = []
        for e in goal:
            if not holds(state, e):
                for a in producers.get(e, ()):
                    if a not in first:
                        first.append(a)
        levels = [np.array(first, dtype=np.int64)]
        level_of = np.full(len(conditions.evidence), -1, dtype=np.int64)
        level_of[levels[0]] = 0
    rebuilt = last is None
    for level in range(depth + 1):
        layer = levels[level]
        if not len(layer):
            break
        _refit(conditions, layer, level_of, level, rebuilt)
        if level == depth:
            break
        if not rebuilt and not _moved(table, level_of, level, untried_parents):
            continue
        if not rebuilt:  # from here on, the levels are built anew
            rebuilt = True
            levels = levels[: level + 1]
            level_of[level_of > level] = -1
        nxt = _next_level(conditions, producers, layer, level, untried_parents, state, level_of)
        level_of[nxt] = level + 1
        levels.append(nxt)
    table.shaped.clear()
    table.lived.clear()
    if rebuilt:
        last = table.goal_chain = _Chain(key, producers, levels, level_of)
    return last.chain


def _refit(
    conditions: Preconditions, layer: np.ndarray, level_of: np.ndarray, level: int, rebuilt: bool
) -> None:
    """Refit the due fits of one level (the table's due set when it is the smaller)."""
    due = conditions.table.due_set
    if rebuilt or len(due) > len(layer):
        conditions.fresh(layer)
        return
    if due:
        due_now = np.fromiter(due, dtype=np.int64, count=len(due))
        evidence = conditions.evidence
        for a in due_now[level_of[due_now] == level].tolist():
            evidence[a].fitted()


def _moved(table, level_of: np.ndarray, level: int, untried_parents: bool) -> bool:
    """Whether a member of ``level`` changed in what the next level is built from since the chain
    was."""
    if any(level_of[a] == level for a in table.shaped):
        return True
    return level == 0 and untried_parents and any(level_of[a] == 0 for a in table.lived)


def _off(state: int, n_features: int) -> np.ndarray:
    """Per feature, whether it is off at ``state``."""
    nbytes = max(1, (n_features + 7) // 8)
    bits = np.unpackbits(
        np.frombuffer(state.to_bytes(nbytes, "little"), dtype=np.uint8), bitorder="little"
    )
    return bits[:n_features] == 0


def _next_level(
    conditions: Preconditions,
    producers: Mapping[Effect, Sequence[int]],
    layer: np.ndarray,
    level: int,
    untried_parents: bool,
    state: int,
    level_of: np.ndarray,
) -> np.ndarray:
    """The producers, not in the chain yet (``level_of`` -1), of the features ``layer``'s conditions
    name that are off here."""
    if untried_parents and level == 0:
        feats = np.concatenate([_level0_features(conditions, int(a), state) for a in layer])
    else:
        conditions.table.flush()
        feats = conditions.table.pos[layer].ravel()
        feats = feats[feats >= 0]
    index = _index(conditions, producers)
    nxt = index.of(_first(feats[_off(state, conditions.n_features)[feats]]))
    nxt = nxt[level_of[nxt] < 0]
    return _first(nxt) if index.multi[nxt].any() else nxt


def _level0_features(conditions: Preconditions, a: int, state: int) -> np.ndarray:
    """The features a goal producer's condition names (its positive literals), or, when it never
    worked, its candidate parents (ascending)."""
    fit = conditions.table.fits[a]
    if fit is None or fit[0].form == "unknown":
        return _parent_features(conditions, a, state)
    return np.array(conditions.table.pos_lists[a], dtype=np.int64)


def goal_chain(
    state: int,
    goal: Sequence[Effect],
    producers: Mapping[Effect, Sequence[int]],
    conditions: Preconditions,
    depth: int,
    untried_parents: bool = False,
) -> list[int]:
    """The actions that reaching ``goal`` from ``state`` may need by the learned model, nearest
    first.

    Level 0 is the producers of the unmet goal effects; level k + 1 the producers of the positive
    literals of level k's learned conditions that do not hold at ``state``. With
    ``untried_parents``, a goal producer that never worked (its condition unknown) brings in the
    producers of its candidate parents: the features off here and off at every one of its failures
    (read monotonically, one of them must be on for it to work), so the goal tests reach for the
    part of the world it needs.

    Args:
        state: the current state.
        goal: the goal's unit effects.
        producers: effect -> the actions whose known effect sets it.
        conditions: the learned preconditions.
        depth: levels below the goal's producers.
        untried_parents: level 1 also takes a never-working goal producer's candidate parents (see
        above).
    """
    if conditions.table is None:
        return chain_loops(state, goal, producers, conditions, depth, untried_parents)
    return chain_array(state, goal, producers, conditions, depth, untried_parents).tolist()


def chain_loops(
    state: int,
    goal: Sequence[Effect],
    producers: Mapping[Effect, Sequence[int]],
    conditions: Preconditions,
    depth: int,
    untried_parents: bool,
) -> list[int]:
    """:func:`goal_chain` as loops over the actions (a small world's: no table)."""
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
        listed = (
            state  # the features already in unmet (or on): a repeated effect brings no new producer
        )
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
    """The features a never-working ``action`` may need: off at ``state``, off at every one of its
    failures and not its own effects (``[]`` when it worked, was never tried, or its failures are
    not read monotonically).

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
    return np.flatnonzero(
        np.unpackbits(
            np.frombuffer(never.to_bytes(nbytes, "little"), dtype=np.uint8), bitorder="little"
        )
    )
