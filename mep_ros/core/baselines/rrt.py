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
        gm_w = [np.uint64((gm >> (64 * i)) & _M64) for i in range(n_words)]
        gw_w = [np.uint64((gw >> (64 * i)) & _M64) for i in range(n_words)]
        states = [root_state]
        parent = [-1]
        via = [-1]
        index = {root_state: 0}
        for i in range(n_words):
            words[i][0] = (root_state >> (64 * i)) & _M64
        bitcount = np.bitwise_count
        flatnonzero = np.flatnonzero
        set_m, keep_m, tog_m = sim.set_m, sim.keep_m, sim.tog_m
        # unit "set one bit" effects (every benchmark world but MiningV2): fast extension choice
        unit = (
            all(k == -1 for k in keep_m)
            and not any(tog_m)
            and all(m and m & (m - 1) == 0 for m in set_m)
        )
        by_bit: dict[int, list[int]] = {}
        if unit:
            for a, m in enumerate(set_m):
                by_bit.setdefault(m, []).append(a)
        step = sim.step
        goal_node = -1
        iters = 0
        for _ in range(budget):
            iters += 1
            cnt = len(states)
            to_goal = rnd() < bias
            # ---- nearest node (Hamming), ties at random
            if to_goal:
                d = bitcount((words[0][:cnt] & gm_w[0]) ^ gw_w[0])
                for i in range(1, n_words):
                    d = d + bitcount((words[i][:cnt] & gm_w[i]) ^ gw_w[i])
                tmask, twant = gm, gw
            else:
                sample = getrandbits(nf)
                d = bitcount(words[0][:cnt] ^ np.uint64(sample & _M64))
                for i in range(1, n_words):
                    d = d + bitcount(words[i][:cnt] ^ np.uint64((sample >> (64 * i)) & _M64))
                tmask, twant = -1, sample
            if cnt == 1:
                near = 0
            else:
                ties = flatnonzero(d == d.min())
                near = int(ties[int(rnd() * len(ties))]) if len(ties) > 1 else int(ties[0])
            s = states[near]
            # ---- the action whose known effect brings s closest to the target
            if unit:
                want_on = twant & tmask & ~s
                cands: list[int] = []
                while want_on:
                    low = want_on & -want_on
                    acts = by_bit.get(low)
                    if acts:
                        cands.extend(acts)
                    want_on ^= low
                if not cands:  # no known effect gets closer; the no-change actions are the best
                    cands = [a for a in range(n) if s & set_m[a] or not tmask & set_m[a]] or list(
                        range(n)
                    )
            else:
                best = None
                cands = []
                for a in range(n):
                    e = ((s | set_m[a]) & keep_m[a]) ^ tog_m[a]
                    dist = ((e ^ twant) & tmask).bit_count()
                    if best is None or dist < best:
                        best, cands = dist, [a]
                    elif dist == best:
                        cands.append(a)
            a = cands[0] if len(cands) == 1 else cands[int(rnd() * len(cands))]
            # ---- simulate the extension through the world (true condition, noise)
            s2 = step(s, a, rng)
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
            cnt = len(states)
            d = bitcount((words[0][1:cnt] & gm_w[0]) ^ gw_w[0])
            for i in range(1, n_words):
                d = d + bitcount((words[i][1:cnt] & gm_w[i]) ^ gw_w[i])
            ties = flatnonzero(d == d.min())
            target = 1 + int(ties[int(rnd() * len(ties))])
        while parent[target] != 0:
            target = parent[target]
        return via[target]


def _factory(nodes: int):
    def make() -> RrtPlanner:
        return RrtPlanner(RrtConfig(nodes=nodes), name=f"rrt{nodes}")

    return make


for _budget in (1000, 10000):
    register(f"rrt{_budget}")(_factory(_budget))
