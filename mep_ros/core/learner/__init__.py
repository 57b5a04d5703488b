"""The MEP learner (paper Section 3): skills, arms, success models, UCB, training, libraries.

Public API (the contract the ROS skill server and the experiment harness code against):
:class:`MepConfig` (default: ``mep_plus``), :data:`VARIANTS` (name -> config), :class:`MepAgent`,
:class:`ExecutionResult`, :class:`TrainReport`, :class:`PursuitResult`, :class:`Proposal`
(:mod:`.results`), the training callbacks (:mod:`.callbacks`), :func:`save_library`,
:func:`load_library`, :func:`ucb_score`, the success models, and the introspection helpers
:func:`format_tree`, :func:`to_dot`, :func:`render`.

Where to look: :mod:`.agent` (the facade) over :mod:`.skills` (data), :mod:`.arms` (trace mining,
arm book), :mod:`.selection` (the arm decision), :mod:`.execution` (running skills),
:mod:`.preconditions` (learned conditions), :mod:`.repair`, :mod:`.models` and
:mod:`.batch_predict` (success models) and :mod:`.memory`; :mod:`.training`, :mod:`.callbacks`,
:mod:`.stopping` (the training loop, what it calls, when it stops); :mod:`.evaluation` (goal
pursuit); :mod:`.results` (what the calls return); :mod:`.library`, :mod:`.library_read`,
:mod:`.library_files`, :mod:`.library_views`, :mod:`.summary` (the library file, its checks, its
pictures and summaries); :mod:`.method` (MEP as methods of the experiment table); :mod:`.config`
(every setting). docs/learner.md.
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
