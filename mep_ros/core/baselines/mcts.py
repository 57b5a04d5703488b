"""Monte-Carlo tree search (UCT), re-planned after every real step (seed paper Section 4).

At every real step a fresh tree is grown from the current state with ``simulations``
iterations through the true (noisy) world, each: descend by UCT (untried actions first, in
random order; then ``W/N + c * sqrt(ln N_parent / N)`` with ``c = 1/sqrt(2)``), expand one
node, roll out uniformly random actions until the goal holds or the remaining episode
horizon is spent, and back the value up the path. Tree nodes are states (closed loop): an
action's outcomes under noise are separate children.

Value of a simulation *(ours)*: the normalised return of the goal reward the Q-learning
baseline uses (0 at the goal, -1 per other step), ``1 - (k - 1) / H`` when the goal is first
reached after ``k`` steps from the root within the remaining horizon ``H``, else 0; so
values lie in [0, 1] and sooner is better. The real action is the root's most visited one
(ties uniformly at random).
"""

from __future__ import annotations

import math
import random

from ..methods import RunResult, register
from ..params import checked_dataclass, integer, number
from ..seeds import derive_seed
from ..world import World
from ._sim import ALL_OF, ALWAYS, ANY_BIT, FastSim, evaluate

#: The exploration constant of the seed paper.
C_UCT = 1.0 / math.sqrt(2.0)


@checked_dataclass
class MctsConfig:
    """Settings of :class:`MctsPlanner`."""

    simulations: int = integer(
        1000, "UCT iterations grown from the current state at every real step", min=1
    )
    c: float = number(C_UCT, "UCT exploration constant (seed paper: 1/sqrt(2))", min=0.0)


class _Node:
    __slots__ = ("state", "visits", "n", "w", "untried", "children")

    def __init__(self, state: int, n_actions: int, rng: random.Random) -> None:
        self.state = state
        self.visits = 0
        self.n = [0] * n_actions
        self.w = [0.0] * n_actions
        untried = list(range(n_actions))
        rng.shuffle(untried)
        self.untried = untried
        self.children: dict[int, _Node] = {}


class MctsPlanner:
    """UCT with a per-step simulation budget (``mcts100``, ``mcts1000``, ``mcts5000``)."""

    def __init__(self, config: MctsConfig | None = None, name: str | None = None) -> None:
        self.config = config or MctsConfig()
        self.name = name or f"mcts{self.config.simulations}"
        self.simulations_run = 0
        self.rollout_steps = 0

    def run(self, world: World, seed: int) -> RunResult:
        """One evaluation episode, searching before every real step."""
        sim = FastSim(world)
        rng = random.Random(derive_seed(seed, self.name, "search"))
        self.simulations_run = 0
        self.rollout_steps = 0
        horizon = world.episode_length
        return evaluate(
            self.name,
            world,
            seed,
            lambda s, t: self.search(sim, s, horizon - t, rng),
            extra={"simulations_per_step": self.config.simulations},
        )

    def search(self, sim: FastSim, root_state: int, horizon: int, rng: random.Random) -> int:
        """The action UCT picks in ``root_state`` with ``horizon`` steps left."""
        n = sim.n_actions
        if horizon <= 0:
            return int(rng.random() * n)
        rnd = rng.random
        randrange = rng.randrange
        kind, cmask, cwant, cany, dnf = sim.kind, sim.cmask, sim.cwant, sim.cany, sim.dnf
        set_m, keep_m, tog_m, prim = sim.set_m, sim.keep_m, sim.tog_m, sim.prim
        single, indep, p = sim.single_flip, sim.independent, sim.p
        nf, nf1 = sim.n_features, sim.n_features - 1
        gm, gw = sim.goal_mask, sim.goal_want
        c = self.config.c
        budget = self.config.simulations
        isq = [0.0] + [1.0 / math.sqrt(i) for i in range(1, budget + 2)]
        log = math.log
        inv_h = 1.0 / horizon
        root = _Node(root_state, n, rng)
        rollout_steps = 0
        for _ in range(budget):
            node = root
            path: list[tuple[_Node, int]] = []
            depth = 0
            value = 0.0
            while True:
                # ---- select an action at this node
                if node.untried:
                    a = node.untried.pop()
                    expand = True
                else:
                    cl = c * math.sqrt(log(node.visits))
                    ns = node.n
                    scores = [w / na + cl * isq[na] for w, na in zip(node.w, ns)]
                    a = scores.index(max(scores))
                    expand = False
                path.append((node, a))
                # ---- one noisy transition (inlined FastSim.step)
                s = node.state
                k = kind[a]
                if (
                    k == ALWAYS
                    or (k == ALL_OF and s & cmask[a] == cwant[a])
                    or (k == ANY_BIT and s & cany[a])
                    or (k > ANY_BIT and any(s & mk == wt for mk, wt in dnf[a]))
                ):
                    s = ((s | set_m[a]) & keep_m[a]) ^ tog_m[a]
                if single:
                    if rnd() < p:
                        f = randrange(nf1)
                        if f >= prim[a]:
                            f += 1
                        s ^= 1 << f
                elif indep:
                    for f in range(nf):
                        if rnd() < p:
                            s ^= 1 << f
                depth += 1
                if s & gm == gw:
                    value = 1.0 - (depth - 1) * inv_h
                    break
                if depth >= horizon:
                    break
                key = s * n + a
                child = node.children.get(key)
                if child is None:
                    node.children[key] = _Node(s, n, rng)
                    expand = True
                if expand:
                    # ---- random rollout from the new state
                    left = horizon - depth
                    j = 0
                    while j < left:
                        a = int(rnd() * n)
                        k = kind[a]
                        if (
                            k == ALWAYS
                            or (k == ALL_OF and s & cmask[a] == cwant[a])
                            or (k == ANY_BIT and s & cany[a])
                            or (k > ANY_BIT and any(s & mk == wt for mk, wt in dnf[a]))
                        ):
                            s = ((s | set_m[a]) & keep_m[a]) ^ tog_m[a]
                        if single:
                            if rnd() < p:
                                f = randrange(nf1)
                                if f >= prim[a]:
                                    f += 1
                                s ^= 1 << f
                        elif indep:
                            for f in range(nf):
                                if rnd() < p:
                                    s ^= 1 << f
                        j += 1
                        if s & gm == gw:
                            value = 1.0 - (depth + j - 1) * inv_h
                            break
                    rollout_steps += j
                    break
                node = child
            # ---- back-propagation
            for nd, act in path:
                nd.visits += 1
                nd.n[act] += 1
                nd.w[act] += value
        self.simulations_run += budget
        self.rollout_steps += rollout_steps
        counts = root.n
        m = max(counts)
        best = [a for a in range(n) if counts[a] == m]
        return best[0] if len(best) == 1 else best[int(rnd() * len(best))]


def _factory(simulations: int):
    def make() -> MctsPlanner:
        return MctsPlanner(MctsConfig(simulations=simulations), name=f"mcts{simulations}")

    return make


for _budget in (100, 1000, 5000):
    register(f"mcts{_budget}")(_factory(_budget))
