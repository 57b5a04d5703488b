"""The MEP learner (paper Section 3): skills, arms, success models, UCB, training, libraries.

Public API (the contract the ROS skill server and the experiment harness code against):
:class:`MepConfig`, :class:`MepAgent`, :class:`ExecutionResult`, :func:`save_library`,
:func:`load_library`, :func:`ucb_score`, the success models, and the introspection helpers
:func:`format_tree`, :func:`to_dot`, :func:`render`.
"""

from .agent import ExecutionResult, MepAgent
from .config import SUCCESS_MODELS, TARGET_MODES, MepConfig
from .library import format_tree, load_library, render, save_library, to_dot
from .models import BetaModel, LogisticModel, SvmPlattModel, fit_platt, make_model
from .ucb import ucb_score

__all__ = [
    "MepConfig", "MepAgent", "ExecutionResult", "save_library", "load_library", "ucb_score",
    "SvmPlattModel", "LogisticModel", "BetaModel", "make_model", "fit_platt",
    "format_tree", "to_dot", "render", "SUCCESS_MODELS", "TARGET_MODES",
]

from .planner import PAPER_CONFIG, PLUS_CONFIG  # noqa: E402 - after the modules planner builds on

#: the learner variants by name: "mep_plus" (ours, what the skill server runs by default) and "mep" (the paper's)
VARIANTS: dict[str, MepConfig] = {"mep_plus": PLUS_CONFIG, "mep": PAPER_CONFIG}
__all__ += ["VARIANTS"]
