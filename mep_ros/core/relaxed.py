"""Relaxed reachability over bitset actions: from which states a goal literal can be reached at all,
and at what cost at least, when what actions clear and need off is ignored.

Both planners over a learned model use it: the goal route's breadth-first search
(:mod:`mep_ros.core.model_plan`) leaves out the states from which a goal literal is out of reach
(that keeps its plans the shortest), and training's optimistic plans
(:mod:`mep_ros.core.learner.optimism`) also take the cost as their estimate. An action is given as
``(needs, sets, clears, cost)``: the features its condition needs on (one term of it: an ``any``
condition is one action per literal), and the features it sets and clears.

The relaxation reads backwards from the literal: each feature an action that reaches it needs on is
reached on its own, at the action's cost more. A state with none of those features on, when no
chain starts from an action that needs nothing on, cannot reach the literal: in any real plan the
first action to set one of the features would need one on already. So leaving such states out of a
search loses no plan.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

#: a literal: (feature index, value 0/1)
Literal = tuple[int, int]
#: an action: (features needed on, features set, features cleared, cost)
Action = tuple[int, int, int, float]


@dataclass(frozen=True)
class Reach:
    """How one literal is reached: ``free``, the cost from a state with none of the chains'
    features on (``inf``: it needs one of them); ``levels``, the cumulative masks of the features
    from which it costs that much, cheapest first; ``features``, all of them."""

    free: float
    levels: tuple[tuple[float, int], ...]
    features: int


def reaches(actions: Iterable[Action], goal: Sequence[Literal]) -> list[Reach]:
    """Per literal of ``goal``, how it is reached (:class:`Reach`) by ``actions``."""
    setters: dict[int, list[Action]] = {}
    clearers: dict[int, list[Action]] = {}
    for act in actions:
        for book, m in ((setters, act[1]), (clearers, act[2])):
            while m:
                low = m & -m
                book.setdefault(low.bit_length() - 1, []).append(act)
                m ^= low
    out = []
    for f, v in goal:
        free = math.inf
        dist: dict[int, float] = {}
        queue: list[tuple[float, int, bool]] = [(0.0, f, bool(v))]
        while queue:
            d, q, on = heapq.heappop(queue)
            if d >= free:
                break
            if on and d > dist.get(q, d):
                continue
            for needs, _, _, cost in (setters if on else clearers).get(q, ()):
                nd = d + cost
                if not needs:
                    free = min(free, nd)
                while needs:
                    low = needs & -needs
                    b = low.bit_length() - 1
                    needs ^= low
                    if nd < dist.get(b, math.inf):
                        dist[b] = nd
                        heapq.heappush(queue, (nd, b, True))
        levels: list[tuple[float, int]] = []
        cum = 0
        for b, d in sorted(dist.items(), key=lambda kv: kv[1]):
            if d >= free:
                break
            cum |= 1 << b
            if levels and levels[-1][0] == d:
                levels[-1] = (d, cum)
            else:
                levels.append((d, cum))
        out.append(Reach(free, tuple(levels), cum))
    return out


def estimate(state: int, goal: Sequence[Literal], reach: Sequence[Reach]) -> float:
    """The relaxed cost from ``state`` to ``goal``: per unmet literal the cheapest chain from a
    feature on in ``state`` (or from nothing); ``inf`` when a literal is out of reach."""
    h = 0.0
    for (f, v), r in zip(goal, reach):
        if (state >> f & 1) == v:
            continue
        best = r.free
        if state & r.features:
            for d, cum in r.levels:
                if state & cum:
                    best = d
                    break
        h += best
    return h


def out_of_reach(state: int, goal: Sequence[Literal], reach: Sequence[Reach]) -> bool:
    """Whether some unmet literal of ``goal`` cannot be reached from ``state`` at all."""
    for (f, v), r in zip(goal, reach):
        if (state >> f & 1) != v and r.free == math.inf and not state & r.features:
            return True
    return False
