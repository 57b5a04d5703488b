"""The seed paper's Table 2 (success over 10 runs; steps of the successful runs, mean and std).

Copied from ``design/WORLDS.md`` / the seed paper. ``None`` steps = no successful run ("--").
A std of ``None`` means the paper printed a single value (one successful run).
"""

from __future__ import annotations

#: method id -> world -> (success rate, steps mean, steps std)
PAPER_TABLE2: dict[str, dict[str, tuple[float, float | None, float | None]]] = {
    "mep": {
        "mining": (0.80, 15.65, 1.56),
        "mining_v2": (0.70, 28.45, 24.21),
        "baking": (1.00, 25.6, 5.016),
        "random": (0.30, 55.9, 9.457),
    },
    "qlearning": {
        "mining": (0.50, 18.6, 5.1),
        "mining_v2": (0.40, 107.2, 68.88),
        "baking": (0.20, 43.0, 46.67),
        "random": (0.0, None, None),
    },
    "mcts100": {
        "mining": (0.10, 63.8, 8.7),
        "mining_v2": (0.30, 65.43, 4.509),
        "baking": (0.40, 50.0, 21.38),
        "random": (0.10, 47.0, 0.0),
    },
    "mcts1000": {
        "mining": (0.10, 38.0, 0.0),
        "mining_v2": (0.70, 43.33, 22.34),
        "baking": (0.20, 27.5, 15.56),
        "random": (0.10, 25.0, 0.0),
    },
    "mcts5000": {
        "mining": (0.20, 37.0, 1.41),
        "mining_v2": (0.70, 56.71, 12.92),
        "baking": (0.30, 22.0, 13.08),
        "random": (0.0, None, None),
    },
    "rrt1000": {
        "mining": (0.60, 31.17, 9.30),
        "mining_v2": (0.20, 73.5, 9.192),
        "baking": (1.00, 33.7, 13.05),
        "random": (0.0, None, None),
    },
    "rrt10000": {
        "mining": (0.40, 31.75, 1.89),
        "mining_v2": (0.50, 25.6, 23.37),
        "baking": (1.00, 29.0, 1.886),
        "random": (0.10, 9.0, 0.0),
    },
}

#: The paper's method labels, for tables.
PAPER_LABELS: dict[str, str] = {
    "mep": "MEP",
    "qlearning": "Q-learning",
    "mcts100": "MCTS (100)",
    "mcts1000": "MCTS (1000)",
    "mcts5000": "MCTS (5000)",
    "rrt1000": "RRT (1000)",
    "rrt10000": "RRT (10000)",
    "oracle": "Oracle (ours)",
    "random": "Random (ours)",
    "mep_plus": "MEP+ (ours, improved)",
}

#: The methods of the paper's table, in its order.
PAPER_METHODS: list[str] = [
    "mep",
    "qlearning",
    "mcts100",
    "mcts1000",
    "mcts5000",
    "rrt1000",
    "rrt10000",
]

#: The paper's worlds, in its order.
PAPER_WORLDS: list[str] = ["mining", "mining_v2", "baking", "random"]


def paper_cell(method: str, world: str) -> tuple[float, float | None, float | None] | None:
    """The paper's (success, steps mean, steps std) for a cell, or ``None`` if it has none."""
    return PAPER_TABLE2.get(method, {}).get(world)
