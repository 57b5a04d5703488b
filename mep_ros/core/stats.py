"""Structure statistics of a world, as the seed paper's Table 1 reports them.

"Average edges per node" is reproduced by ``1 + (required outgoing edges of the node)``:
an edge ``p -> i`` is required when every way of satisfying action *i*'s condition needs
``p`` (a sole parent, or a conjunction; an OR over several parents is not counted), and each
consuming side effect (an effect on a feature other than the acting one) counts as one
outgoing edge of the consumed feature. The spread is the population standard deviation.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .conditions import required_features
from .world import World


@dataclass(frozen=True)
class WorldStats:
    """Table 1 figures of a world."""

    name: str
    nodes: int
    actions: int
    edges_per_node_mean: float
    edges_per_node_std: float
    state_space: int
    required_edges: int
    consumption_edges: int

    def to_dict(self) -> dict:
        """A JSON-friendly mapping (``state_space`` as an exact integer)."""
        return asdict(self)


def structure_stats(world: World) -> WorldStats:
    """Compute :class:`WorldStats` for ``world``."""
    out_edges = [0] * world.n_features
    required = consumption = 0
    for a in world.actions:
        for f in required_features(a.condition):
            out_edges[world.feature_index[f]] += 1
            required += 1
        for f, _ in a.effect.assignments:
            i = world.feature_index[f]
            if i != a.primary:
                out_edges[i] += 1
                consumption += 1
    per_node = [1 + e for e in out_edges]
    mean = sum(per_node) / len(per_node)
    std = math.sqrt(sum((x - mean) ** 2 for x in per_node) / len(per_node))
    return WorldStats(
        world.name,
        world.n_features,
        world.n_actions,
        mean,
        std,
        2**world.n_features,
        required,
        consumption,
    )
