"""The MEP learner (paper Section 3): skills, arms, success models, UCB, training, libraries.

Public API (the contract the ROS skill server and the experiment harness code against):
:class:`MepConfig` (default: ``mep_plus``), :data:`VARIANTS` (name -> config), :class:`MepAgent`,
:class:`ExecutionResult`, :class:`TrainReport`, :class:`PursuitResult`, :class:`Proposal` (:mod:`.results`),
the training callbacks (:mod:`.callbacks`), :func:`save_library`,
:func:`load_library`, :func:`ucb_score`, the success models, and the introspection helpers
:func:`format_tree`, :func:`to_dot`, :func:`render`.
"""

from .agent import MepAgent
from .callbacks import CallbackList, ProgressCallback, TrainCallback
from .config import SUCCESS_MODELS, VARIANTS, MepConfig
from .library_files import load_library, save_library
from .library_views import format_tree, render, to_dot
from .models import BetaModel, LogisticModel, SvmPlattModel, fit_platt, make_model
from .results import ExecutionResult, Proposal, PursuitResult, TrainReport
from .ucb import ucb_score

__all__ = [
    "SUCCESS_MODELS",
    "VARIANTS",
    "BetaModel",
    "CallbackList",
    "ExecutionResult",
    "LogisticModel",
    "MepAgent",
    "MepConfig",
    "ProgressCallback",
    "Proposal",
    "PursuitResult",
    "SvmPlattModel",
    "TrainCallback",
    "TrainReport",
    "fit_platt",
    "format_tree",
    "load_library",
    "make_model",
    "render",
    "save_library",
    "to_dot",
    "ucb_score",
]
