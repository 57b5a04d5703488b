"""The two reference planners of the table: the oracle (floor on steps) and random (floor on
success).

- ``oracle`` (ours): knows the true conditions; follows :class:`~mep_ros.core.oracle.OraclePolicy`
  (a shortest noise-free plan, re-planned whenever noise moved the state off the plan).
- ``random`` (ours): a uniformly random primitive action at every step.
"""

from __future__ import annotations

import random
import time

from ..methods import RunResult, register
from ..oracle import OraclePolicy
from ..seeds import derive_seed
from ..world import World
from ._sim import evaluate


class OraclePlanner:
    """Shortest plans under the hidden conditions, re-planned after noise (no training)."""

    name = "oracle"

    def run(self, world: World, seed: int) -> RunResult:
        """One evaluation episode following the oracle."""
        t0 = time.perf_counter()
        policy = OraclePolicy(world)
        setup = time.perf_counter() - t0
        return evaluate(self.name, world, seed, lambda s, t: policy.act(s), train_seconds=setup)


class RandomPlanner:
    """Uniformly random primitive actions (its own seeded generator)."""

    name = "random"

    def run(self, world: World, seed: int) -> RunResult:
        """One evaluation episode of random actions."""
        rng = random.Random(derive_seed(seed, "random", "policy"))
        n = world.n_actions
        return evaluate(self.name, world, seed, lambda s, t: rng.randrange(n))


@register("oracle")
def _oracle() -> OraclePlanner:
    return OraclePlanner()


@register("random")
def _random() -> RandomPlanner:
    return RandomPlanner()
