"""The baselines of the experiment table, all behind the :class:`~mep_ros.core.methods.Method`
interface.

Importing this package registers ``qlearning``, ``mcts100``, ``mcts1000``, ``mcts5000``,
``rrt1000``, ``rrt10000``, ``oracle`` and ``random`` in :data:`mep_ros.core.methods.REGISTRY`.
Where to look: :mod:`.qlearning`, :mod:`.mcts`, :mod:`.rrt`, :mod:`.simple` (oracle and random), and
:mod:`._sim`, the flat simulator and evaluation episode they share.
"""

from __future__ import annotations

from ..seeds import derive_seed
from . import mcts, qlearning, rrt, simple  # noqa: F401  (registration)
from ._sim import FastSim, evaluate
from .mcts import MctsConfig, MctsPlanner
from .qlearning import QLearningConfig, QLearningPlanner
from .rrt import RrtConfig, RrtPlanner
from .simple import OraclePlanner, RandomPlanner

__all__ = [
    "FastSim",
    "derive_seed",
    "evaluate",
    "MctsConfig",
    "MctsPlanner",
    "QLearningConfig",
    "QLearningPlanner",
    "RrtConfig",
    "RrtPlanner",
    "OraclePlanner",
    "RandomPlanner",
]
