"""RRT over discrete states, re-planned after every real step (seed paper Section 4).

At every real step a fresh tree is grown from the current state with at most ``nodes``
extension attempts (so at most ``nodes`` new nodes). Each attempt:

- sample: with probability ``goal_bias`` = 0.05 the goal, else a uniformly random state;
- nearest node by Hamming distance to the sample (for the goal, a partial assignment, the
  distance counts only the goal's features); ties uniformly at random;
- extend: the action whose *known* effect brings that node closest to the sample (ties
  uniformly at random), simulated through the true, noisy world; the outcome joins the tree
  unless it is already in it;
- stop as soon as a node meets the goal.

The real action is the first action of the path to the goal node, or, when no node meets the
goal, of the path to a node nearest the goal (goal-feature Hamming distance, ties at random
among non-root nodes). Nearest-node queries are vectorised with numpy popcounts over the
tree's states packed in 64-bit words.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..methods import RunResult, register
from ..params import checked_dataclass, integer, number
from ..seeds import derive_seed
from ..world import World
from ._sim import FastSim, evaluate

_M64 = (1 << 64) - 1


@checked_dataclass
class RrtConfig:
    """Settings of :class:`RrtPlanner`."""

    nodes: int = integer(
        1000, "extension attempts (at most as many new nodes) at every real step", min=1
    )
    goal_bias: float = number(
        0.05, "probability of sampling the goal instead of a random state", min=0.0, max=1.0
    )


class RrtPlanner:
    """RRT with a per-step node budget (``rrt1000``, ``rrt10000``)."""

    def __init__(self, config: RrtConfig | None = None, name: str | None = None) -> None:
        self.config = config or RrtConfig()
        self.name = name or f"rrt{self.config.nodes}"
        self.iterations = 0
        self.goal_trees = 0

    def run(self, world: World, seed: int) -> RunResult:
        """One evaluation episode, growing a tree before every real step."""
        sim = FastSim(world)
        rng = random.Random(derive_seed(seed, self.name, "search"))
        self.iterations = 0
        self.goal_trees = 0
        result = evaluate(
            self.name,
            world,
            seed,
            lambda s, t: self.search(sim, s, rng),
            extra={"nodes_per_step": self.config.nodes},
        )
        result.extra["trees_reaching_goal"] = self.goal_trees
        result.extra["extension_attempts"] = self.iterations
        return result

    def search(self, sim: FastSim, root_state: int, rng: random.Random) -> int:
        """The first action of the path RRT finds from ``root_state``."""
        n, nf = sim.n_actions, sim.n_features
        budget = self.config.nodes
        bias = self.config.goal_bias
        rnd = rng.random
        getrandbits = rng.getrandbits
        gm, gw = sim.goal_mask, sim.goal_want
        n_words = max(1, (nf + 63) // 64)
        words = [np.zeros(budget + 1, dtype=np.uint64) for _ in range(n_words)]
        gm_w, gw_w = _as_words(gm, n_words), _as_words(gw, n_words)
        states = [root_state]
        parent = [-1]
        via = [-1]
        index = {root_state: 0}
        for i in range(n_words):
            words[i][0] = (root_state >> (64 * i)) & _M64
        choose = _Extension(sim)
        goal_node = -1
        iters = 0
        for _ in range(budget):
            iters += 1
            cnt = len(states)
            # ---- nearest node (Hamming), ties at random
            if rnd() < bias:
                d = _hamming(words, 0, cnt, gm_w, gw_w)
                tmask, twant = gm, gw
            else:
                sample = getrandbits(nf)
                d = _hamming(words, 0, cnt, None, _as_words(sample, n_words))
                tmask, twant = -1, sample
            near = 0 if cnt == 1 else _pick(np.flatnonzero(d == d.min()), rnd)
            s = states[near]
            # ---- the action whose known effect brings s closest to the target, simulated
            # through the world (true condition, noise)
            a = _pick(choose.candidates(s, tmask, twant), rnd)
            s2 = sim.step(s, a, rng)
            if s2 in index:
                continue
            j = len(states)
            index[s2] = j
            states.append(s2)
            parent.append(near)
            via.append(a)
            for i in range(n_words):
                words[i][j] = (s2 >> (64 * i)) & _M64
            if s2 & gm == gw:
                goal_node = j
                break
        self.iterations += iters
        if goal_node >= 0:
            self.goal_trees += 1
            target = goal_node
        elif len(states) == 1:
            return int(rnd() * n)
        else:
            d = _hamming(words, 1, len(states), gm_w, gw_w)
            ties = np.flatnonzero(d == d.min())
            target = 1 + int(ties[int(rnd() * len(ties))])
        while parent[target] != 0:
            target = parent[target]
        return via[target]


def _as_words(x: int, n_words: int) -> list[np.uint64]:
    """``x`` as 64-bit words, lowest first (``-1``: every bit)."""
    return [np.uint64((x >> (64 * i)) & _M64) for i in range(n_words)]


def _hamming(
    words: list[np.ndarray], lo: int, hi: int, mask: list | None, want: list
) -> np.ndarray:
    """Per node ``lo..hi-1``: how many of ``mask``'s bits (``None``: all) differ from ``want``."""
    if mask is None:
        d = np.bitwise_count(words[0][lo:hi] ^ want[0])
        for i in range(1, len(words)):
            d = d + np.bitwise_count(words[i][lo:hi] ^ want[i])
        return d
    d = np.bitwise_count((words[0][lo:hi] & mask[0]) ^ want[0])
    for i in range(1, len(words)):
        d = d + np.bitwise_count((words[i][lo:hi] & mask[i]) ^ want[i])
    return d


def _pick(items: Sequence[Any], rnd: Callable[[], float]) -> int:
    """One of ``items`` at random (the only one without a draw)."""
    return int(items[0]) if len(items) == 1 else int(items[int(rnd() * len(items))])


class _Extension:
    """The actions whose known effect brings a state closest to a target."""

    def __init__(self, sim: FastSim) -> None:
        self.n = sim.n_actions
        self.set_m, self.keep_m, self.tog_m = sim.set_m, sim.keep_m, sim.tog_m
        # unit "set one bit" effects (every benchmark world but MiningV2): fast extension choice
        self.unit = (
            all(k == -1 for k in self.keep_m)
            and not any(self.tog_m)
            and all(m and m & (m - 1) == 0 for m in self.set_m)
        )
        self.by_bit: dict[int, list[int]] = {}
        if self.unit:
            for a, m in enumerate(self.set_m):
                self.by_bit.setdefault(m, []).append(a)

    def candidates(self, s: int, tmask: int, twant: int) -> list[int]:
        if self.unit:
            return self._unit(s, tmask, twant)
        set_m, keep_m, tog_m = self.set_m, self.keep_m, self.tog_m
        best = None
        cands: list[int] = []
        for a in range(self.n):
            e = ((s | set_m[a]) & keep_m[a]) ^ tog_m[a]
            dist = ((e ^ twant) & tmask).bit_count()
            if best is None or dist < best:
                best, cands = dist, [a]
            elif dist == best:
                cands.append(a)
        return cands

    def _unit(self, s: int, tmask: int, twant: int) -> list[int]:
        want_on = twant & tmask & ~s
        cands: list[int] = []
        while want_on:
            low = want_on & -want_on
            acts = self.by_bit.get(low)
            if acts:
                cands.extend(acts)
            want_on ^= low
        if not cands:  # no known effect gets closer; the no-change actions are the best
            set_m = self.set_m
            cands = [a for a in range(self.n) if s & set_m[a] or not tmask & set_m[a]]
            cands = cands or list(range(self.n))
        return cands


def _factory(nodes: int):
    def make() -> RrtPlanner:
        return RrtPlanner(RrtConfig(nodes=nodes), name=f"rrt{nodes}")

    return make


for _budget in (1000, 10000):
    register(f"rrt{_budget}")(_factory(_budget))
