"""Tabular Q-learning, with the seed paper's settings (Section 4).

Q initialised to 0, discount 0.99, learning rate 0.1, epsilon-greedy with epsilon 0.1,
reward 0 on the transition that reaches the goal (terminal) and -1 otherwise, 20,000
training episodes of the world's episode length from its initial state, simulated through
the true (noisy) world with the planner's own generator; then one greedy evaluation episode
(ties broken uniformly at random, unseen states act at random).

The table is sparse: ``Q[state]`` maps only the actions tried in that state to their value;
an untried action has the initial value 0. Every value is <= 0 (rewards are 0 or -1 and
Q starts at 0), so the greedy choice is uniform among the actions whose value is 0 (the
untried ones and those that reached the goal) as long as there is one, else the argmax of
the tried values. This is exactly the dense algorithm, at a fraction of its memory on
worlds where most states are seen once.
"""

from __future__ import annotations

import random
import time

from ..methods import RunResult, register, register_budgeted
from ..params import checked_dataclass, integer, number
from ..seeds import derive_seed
from ..world import World
from ._sim import ALL_OF, ALWAYS, ANY_BIT, FastSim, evaluate


@checked_dataclass
class QLearningConfig:
    """Settings of :class:`QLearningPlanner` (defaults: the seed paper's)."""

    episodes: int = integer(
        20_000, "training episodes of the world's episode length from its initial state", min=0
    )
    gamma: float = number(0.99, "discount", min=0.0, max=1.0)
    alpha: float = number(0.1, "learning rate", min=0.0, max=1.0)
    epsilon: float = number(
        0.1, "probability of a random action while training (epsilon-greedy)", min=0.0, max=1.0
    )
    max_steps: int = integer(
        0,
        "stop training after this many primitive steps (the episode in progress is cut); "
        "0 = no cap",
        min=0,
    )


def _greedy(q: dict[int, float] | None, n: int, rnd) -> int:
    """A greedy action for the row ``q`` (uniform among ties); ``rnd`` = ``rng.random``."""
    if q is None:
        return int(rnd() * n)
    if len(q) < n:  # some action still has its initial value 0 = the maximum
        while True:
            a = int(rnd() * n)
            v = q.get(a)
            if v is None or v >= 0.0:
                return a
    m = max(q.values())
    best = [a for a, v in q.items() if v == m]
    return best[0] if len(best) == 1 else best[int(rnd() * len(best))]


class QLearningPlanner:
    """Tabular Q-learning, trained through the world as a simulator, then a greedy episode."""

    name = "qlearning"

    def __init__(self, config: QLearningConfig | None = None, name: str = "qlearning") -> None:
        self.config = config or QLearningConfig()
        self.name = name
        self.train_successes = 0

    def train(self, world: World, seed: int) -> tuple[dict[int, dict[int, float]], int]:
        """Train a Q table; returns it and the number of primitive training steps."""
        cfg = self.config
        sim = FastSim(world)
        rng = random.Random(derive_seed(seed, self.name, "train"))
        rnd = rng.random
        randrange = rng.randrange
        n = sim.n_actions
        nf1 = sim.n_features - 1
        kind, cmask, cwant, cany, dnf = sim.kind, sim.cmask, sim.cwant, sim.cany, sim.dnf
        set_m, keep_m, tog_m, prim = sim.set_m, sim.keep_m, sim.tog_m, sim.prim
        single, indep, p = sim.single_flip, sim.independent, sim.p
        gm, gw = sim.goal_mask, sim.goal_want
        gamma, alpha, eps = cfg.gamma, cfg.alpha, cfg.epsilon
        horizon = world.episode_length
        s0 = world.initial_state
        Q: dict[int, dict[int, float]] = {}
        Qget = Q.get
        steps = 0
        reached = 0
        self.train_successes = 0
        if s0 & gm == gw:
            return Q, 0
        cap = cfg.max_steps or -1
        for _ in range(cfg.episodes):
            if steps == cap:
                break
            s = s0
            row = Qget(s)
            for _t in range(horizon):
                if steps == cap:
                    break
                # epsilon-greedy choice (a state without a row: uniform, as _greedy draws it)
                a = int(rnd() * n) if rnd() < eps else _greedy(row, n, rnd)
                # transition (inlined FastSim.step)
                k = kind[a]
                if (
                    k == ALWAYS
                    or (k == ALL_OF and s & cmask[a] == cwant[a])
                    or (k == ANY_BIT and s & cany[a])
                    or (k > ANY_BIT and any(s & mk == wt for mk, wt in dnf[a]))
                ):
                    s2 = ((s | set_m[a]) & keep_m[a]) ^ tog_m[a]
                else:
                    s2 = s
                if single:
                    if rnd() < p:
                        f = randrange(nf1)
                        if f >= prim[a]:
                            f += 1
                        s2 ^= 1 << f
                elif indep:
                    s2 = _independent(s2, sim.n_features, p, rnd)
                steps += 1
                if row is None:
                    row = Q[s] = {}
                q = row.get(a, 0.0)
                if s2 & gm == gw:  # terminal, reward 0
                    row[a] = q - alpha * q
                    reached += 1
                    break
                row2 = Qget(s2)
                if row2 is None or len(row2) < n:
                    m2 = 0.0
                else:
                    m2 = max(row2.values())
                row[a] = q + alpha * (-1.0 + gamma * m2 - q)
                s, row = s2, row2
        self.train_successes = reached
        return Q, steps

    def run(self, world: World, seed: int) -> RunResult:
        """Train for ``config.episodes`` episodes, then one greedy evaluation episode."""
        t0 = time.perf_counter()
        Q, steps = self.train(world, seed)
        train_seconds = time.perf_counter() - t0
        rng = random.Random(derive_seed(seed, self.name, "eval"))
        rnd = rng.random
        n = world.n_actions
        return evaluate(
            self.name,
            world,
            seed,
            lambda s, t: _greedy(Q.get(s), n, rnd),
            train_steps=steps,
            train_seconds=train_seconds,
            extra={
                "train_episodes": self.config.episodes,
                "train_episodes_at_goal": self.train_successes,
                "q_states": len(Q),
            },
        )


def _independent(state: int, n_features: int, p: float, rnd) -> int:
    for k in range(n_features):
        if rnd() < p:
            state ^= 1 << k
    return state


@register("qlearning")
def _qlearning() -> QLearningPlanner:
    return QLearningPlanner()


@register_budgeted("qlearning")
def _qlearning_budget(steps: int) -> QLearningPlanner:
    """Q-learning given ``steps`` primitive steps (its episodes cut to that budget)."""
    return QLearningPlanner(QLearningConfig(max_steps=steps), name=f"qlearning@{steps}")
