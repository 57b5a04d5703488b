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
        budget = self.config.simulations
        tree = _Search(sim, rng, self.config.c, budget, horizon)
        root = _Node(root_state, n, rng)
        for _ in range(budget):
            tree.simulate(root)
        self.simulations_run += budget
        self.rollout_steps += tree.rollout_steps
        counts = root.n
        m = max(counts)
        best = [a for a in range(n) if counts[a] == m]
        return best[0] if len(best) == 1 else best[int(rng.random() * len(best))]


class _Search:
    """One UCT search's constants and its hot loop: descend, expand, roll out, back up."""

    def __init__(self, sim: FastSim, rng: random.Random, c: float, budget: int, horizon: int):
        self.sim, self.n, self.rng, self.c, self.horizon = sim, sim.n_actions, rng, c, horizon
        self.step = sim.stepper(rng)
        self.gm, self.gw = sim.goal_mask, sim.goal_want
        self.isq = [0.0] + [1.0 / math.sqrt(i) for i in range(1, budget + 2)]
        self.inv_h = 1.0 / horizon
        self.rollout_steps = 0

    def simulate(self, root: _Node) -> None:
        """One simulation from ``root``: the path it took gets the value it found."""
        node, path, depth, value = root, [], 0, 0.0
        step, gm, gw, n, horizon = self.step, self.gm, self.gw, self.n, self.horizon
        while True:
            a, expand = self.choose(node)
            path.append((node, a))
            s = step(node.state, a)
            depth += 1
            if s & gm == gw:
                value = 1.0 - (depth - 1) * self.inv_h
                break
            if depth >= horizon:
                break
            key = s * n + a
            child = node.children.get(key)
            if child is None:
                node.children[key] = _Node(s, n, self.rng)
                expand = True
            if expand:
                value = self.rollout(s, depth)
                break
            node = child
        for nd, act in path:
            nd.visits += 1
            nd.n[act] += 1
            nd.w[act] += value

    def choose(self, node: _Node) -> tuple[int, bool]:
        """The action to take at ``node`` (an untried one first, else the best UCB score), and
        whether it expands the tree."""
        if node.untried:
            return node.untried.pop(), True
        cl = self.c * math.sqrt(math.log(node.visits))
        isq = self.isq
        scores = [w / na + cl * isq[na] for w, na in zip(node.w, node.n)]
        return scores.index(max(scores)), False

    def rollout(self, s: int, depth: int) -> float:
        """A random rollout from ``s`` after ``depth`` steps: its value (0: the goal not met).

        Single-flip noise (every benchmark world's) has the transition inlined: the hottest loop.
        """
        gm, gw, n, rnd = self.gm, self.gw, self.n, self.rng.random
        left = self.horizon - depth
        j = 0
        value = 0.0
        sim = self.sim
        if not sim.single_flip:
            step = self.step
            while j < left:
                s = step(s, int(rnd() * n))
                j += 1
                if s & gm == gw:
                    value = 1.0 - (depth + j - 1) * self.inv_h
                    break
            self.rollout_steps += j
            return value
        kind, cmask, cwant, cany, dnf = sim.kind, sim.cmask, sim.cwant, sim.cany, sim.dnf
        set_m, keep_m, tog_m, prim = sim.set_m, sim.keep_m, sim.tog_m, sim.prim
        randrange, p, nf1 = self.rng.randrange, sim.p, sim.n_features - 1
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
            if rnd() < p:
                f = randrange(nf1)
                if f >= prim[a]:
                    f += 1
                s ^= 1 << f
            j += 1
            if s & gm == gw:
                value = 1.0 - (depth + j - 1) * self.inv_h
                break
        self.rollout_steps += j
        return value


def _factory(simulations: int):
    def make() -> MctsPlanner:
        return MctsPlanner(MctsConfig(simulations=simulations), name=f"mcts{simulations}")

    return make


for _budget in (100, 1000, 5000):
    register(f"mcts{_budget}")(_factory(_budget))
