"""The learner's settings: one frozen, validated dataclass.

Every choice the paper leaves open is a field here, with the project's default reading
(marked *(ours)* in ``docs/learner.md``), so a user or a ROS parameter file can switch to
another reading. :meth:`MepConfig.from_dict` / :meth:`MepConfig.to_dict` carry it through
ROS parameters and the library file.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

from ..errors import ConfigError

#: Names of the success models :func:`mep_ros.core.learner.models.make_model` understands.
SUCCESS_MODELS = ("svm", "logistic", "beta")
#: Exploration target choices for training (see :meth:`MepAgent.train`).
TARGET_MODES = ("uniform", "curriculum", "novelty", "goal")


@dataclass(frozen=True)
class MepConfig:
    """Settings of a :class:`~mep_ros.core.learner.agent.MepAgent`.

    The paper's settings are ``epsilon=0.2`` (refinement), ``delta=0.1`` (retirement) and 5,000
    training steps; everything else is our reading (see ``docs/learner.md``).
    """

    #: UCB exploration weight of eq. (5) (the paper gives no number; chosen on the worlds).
    gamma: float = 0.5
    #: probability of refining (randomly pruning) the selected arm (paper: 0.2).
    epsilon: float = 0.2
    #: retirement threshold on an arm's marginal success probability (paper: 0.1).
    delta: float = 0.1
    #: longest arm created from a trace window *(ours)*.
    max_arm_length: int = 6
    #: most arms per skill; the lowest-UCB arm is evicted before a new one enters *(ours)*.
    max_arms: int = 64
    #: tries before an arm can be retired *(ours)*.
    min_tries: int = 3
    #: retired/evicted arms remembered per skill (so they are not re-admitted); the oldest are
    #: forgotten beyond this, keeping a long-running server's memory bounded *(ours)*.
    max_retired: int = 256
    #: nesting depth cap of skill execution *(ours)*.
    max_depth: int = 4
    #: success model: "svm" (paper: RBF SVC + Platt), "logistic" or "beta".
    success_model: str = "svm"
    #: probability of a uniformly random primitive action at a training decision *(ours)*.
    p_random: float = 0.3
    #: primitive steps of one training run (paper: 5,000).
    train_steps: int = 5000
    #: evaluation without exploration (gamma = 0, no refinement, tried arms before untried ones).
    greedy_eval: bool = True
    #: primitive steps per training episode before the world is reset; 0 = the world's episode length.
    train_episode_length: int = 0
    #: how training picks a target effect: "uniform" over unmet effects, "curriculum" (the world's
    #: when it has one, else uniform), "novelty" (prefer rarely achieved effects) or "goal" (the
    #: world's test goal half of the time, else uniform) *(ours)*.
    target_mode: str = "uniform"
    #: stop an arm as soon as the skill's effect holds *(ours)*.
    early_stop: bool = True
    #: keep only windows whose last element is where the effect first appeared *(ours)*.
    trim_tail: bool = True
    #: the primitive arms a skill starts with are never retired or evicted *(ours)*.
    keep_initial_arms: bool = True
    #: samples (and both classes) needed before a success model is fitted instead of the counts.
    min_fit_samples: int = 8
    #: refit a model when its dataset grew by this factor since the last fit.
    refit_growth: float = 1.5
    #: cap of each (skill, arm) dataset (reservoir sampling beyond it).
    dataset_cap: int = 256
    #: size of the reservoir of recently seen states used for the marginal success probability.
    state_memory: int = 64
    #: SVM regularisation C.
    svm_c: float = 1.0
    #: logistic regression inverse regularisation C.
    logistic_c: float = 1.0
    #: (ours, mep_plus) a window ending in a call of skill e counts for e with that call replaced
    #: by the arm it ran, so successful nested arms grow into longer arms of their own skill.
    inline_self: bool = False
    #: a window's observation counts as a success of the arm it creates or matches (the paper's
    #: "accumulate statistics"); off: new arms start untried and only executions count *(ours)*.
    count_windows: bool = True
    #: elements that changed nothing (a failed action, a skill that achieved nothing) are left out
    #: of traces, so windows are made of state-changing elements only *(ours)*.
    skip_noops: bool = True
    #: a new skill for every observed unit effect (ALGORITHM.md's reading, noise effects included);
    #: off: skills only for the unit effects some action is known to have *(ours)*.
    observed_skills: bool = True
    #: consecutive do-nothing skill calls before pursue gives up.
    max_idle: int = 12
    #: (ours, mep_plus) every primitive execution, wherever it happens (random exploration, inside
    #: any arm), is an observation of the primitive arm ``(a,)`` of each skill whose effect ``a`` is
    #: known to have, so primitive arms' success models see failures as well as successes.
    learn_primitives: bool = False
    #: (ours, mep_plus) precondition repair: when the selected arm's P(success | s) is below
    #: ``repair_below``, prepend to the skill's most successful arm the skills of the features that
    #: were 1 in at least ``repair_support`` of its successful start states and are 0 now
    #: (at most ``repair_max`` of them, rarest first), add that arm and run it.
    repair: bool = False
    #: (ours, mep_plus) clean traces: an element that failed (a primitive whose known effect did not
    #: happen, a skill whose effect was not reached) ends the trace window, and a change the last
    #: element's known effects do not explain (noise) makes no arm: arms are cut only from runs of
    #: elements that did what they are for.
    clean_traces: bool = False
    #: (ours, mep_plus) ``||arm||`` in eq. (5) is the arm's mean primitive steps per execution (its
    #: element count until it has run), so an arm that reaches its effect through a long detour
    #: (a side effect of a deep skill) no longer outranks the direct one.
    length_by_steps: bool = False
    #: (ours, mep_plus) arms are cut only for the known effects of the window's last element (a
    #: primitive action), not for side effects a nested skill happened to cause on its way.
    intended_only: bool = False
    repair_below: float = 0.5
    repair_support: float = 0.85
    repair_max: int = 3
    #: the model probe adds prerequisites until the predicted P(success) reaches this.
    repair_target: float = 0.5
    #: in training, the probability of leaving out a random subset of a repaired arm's prerequisites
    #: (the paper's refinement by random pruning, applied to repairs): without it the agent's own
    #: habits make irrelevant features look necessary.
    repair_prune: float = 0.0
    #: (ours, mep_plus) with ``repair``: run a primitive arm when its P(success | s) reaches
    #: ``repair_below``, else the repaired arm; other arms are chosen by UCB only when no repair applies.
    repair_first: bool = False

    def __post_init__(self) -> None:
        def num(name: str, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                raise ConfigError(f"MepConfig.{name}: expected a number, got {v!r}")
            if v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi):
                lb = "(" if lo_open else "["
                rb = ")" if hi_open else "]"
                raise ConfigError(f"MepConfig.{name}: {v!r} is outside {lb}{lo}, {hi}{rb}")

        def integer(name: str, lo: int) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(f"MepConfig.{name}: expected an integer, got {v!r}")
            if v < lo:
                raise ConfigError(f"MepConfig.{name}: {v!r} is below the minimum {lo}")

        num("gamma", 0.0, math.inf)
        num("epsilon", 0.0, 1.0)
        num("delta", 0.0, 1.0, hi_open=True)
        integer("max_arm_length", 1)
        integer("max_arms", 2)
        integer("min_tries", 1)
        integer("max_retired", 0)
        integer("max_depth", 1)
        if self.success_model not in SUCCESS_MODELS:
            raise ConfigError(
                f"MepConfig.success_model: unknown model {self.success_model!r}; expected one of {', '.join(SUCCESS_MODELS)}"
            )
        num("p_random", 0.0, 1.0)
        integer("train_steps", 0)
        integer("train_episode_length", 0)
        if self.target_mode not in TARGET_MODES:
            raise ConfigError(
                f"MepConfig.target_mode: unknown mode {self.target_mode!r}; expected one of {', '.join(TARGET_MODES)}"
            )
        num("repair_below", 0.0, 1.0)
        num("repair_support", 0.0, 1.0, lo_open=True)
        integer("repair_max", 1)
        num("repair_target", 0.0, 1.0)
        num("repair_prune", 0.0, 1.0)
        for name in ("greedy_eval", "early_stop", "trim_tail", "keep_initial_arms", "inline_self", "count_windows",
                     "skip_noops", "observed_skills", "learn_primitives", "repair", "clean_traces", "length_by_steps", "intended_only", "repair_first"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"MepConfig.{name}: expected true or false, got {getattr(self, name)!r}")
        integer("min_fit_samples", 2)
        integer("max_idle", 1)
        num("refit_growth", 1.0, math.inf, lo_open=True)
        integer("dataset_cap", 4)
        integer("state_memory", 1)
        num("svm_c", 0.0, math.inf, lo_open=True)
        num("logistic_c", 0.0, math.inf, lo_open=True)

    def to_dict(self) -> dict[str, Any]:
        """All fields as a JSON-able dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "MepConfig":
        """A config from a mapping; unknown keys raise :class:`ConfigError` naming them."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"MepConfig: expected a mapping, got {type(d).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"MepConfig: unknown field(s) {', '.join(map(str, unknown))}; known: {', '.join(sorted(names))}")
        kw = dict(d)
        # ROS parameters and JSON give floats for ints sometimes; accept integral floats for int fields
        for f in dataclasses.fields(cls):
            if f.name in kw and f.type in ("int", int) and isinstance(kw[f.name], float) and kw[f.name].is_integer():
                kw[f.name] = int(kw[f.name])
            if f.name in kw and f.type in ("float", float) and isinstance(kw[f.name], int) and not isinstance(kw[f.name], bool):
                kw[f.name] = float(kw[f.name])
        return cls(**kw)

    def replace(self, **changes: Any) -> "MepConfig":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)
