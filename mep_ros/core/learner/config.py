"""The learner's settings: one frozen dataclass whose every field declares its range and default
once.

``MepConfig()`` is ``mep_plus``, the learner the skill server runs by default;
:meth:`MepConfig.paper` is the paper's reading (``mep``). Every field carries its allowed range
(or choices) in its :class:`~mep_ros.core.params.Spec`, and construction validates all of them from
that one declaration (:func:`mep_ros.core.params.checked_dataclass`), with errors naming the
parameter, the value given and what is allowed. :meth:`MepConfig.from_dict` /
:meth:`MepConfig.to_dict` carry it through ROS parameters and the library file. See
``docs/learner.md`` for what each mechanism does and what it measured.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from ..model_plan import PLAN_SUPPORT
from ..params import checked_dataclass, choice, describe, flag, from_mapping, integer, number

#: Names of the success models :func:`mep_ros.core.learner.models.make_model` understands.
SUCCESS_MODELS = ("svm", "logistic", "beta")


@checked_dataclass
class MepConfig:
    """Settings of a :class:`~mep_ros.core.learner.agent.MepAgent`; the defaults are ``mep_plus``.

    The paper's settings are ``epsilon=0.2`` (refinement), ``delta=0.1`` (retirement) and 5,000
    training steps; everything else is our reading (see ``docs/learner.md``).
    """

    # ---- the paper's mechanisms (Section 3) and their numbers
    gamma: float = number(
        0.5, "UCB exploration weight of eq. (5) (the paper gives no number)", min=0.0
    )
    epsilon: float = number(
        0.2,
        "probability of refining (randomly pruning) the selected arm (paper: 0.2)",
        min=0.0,
        max=1.0,
    )
    delta: float = number(
        0.1,
        "retirement threshold on an arm's marginal success (paper: 0.1)",
        min=0.0,
        max=1.0,
        max_open=True,
    )
    max_arm_length: int = integer(6, "longest arm cut from a trace window (ours)", min=1)
    max_arms: int = integer(
        64, "most arms per skill; the lowest-UCB arm is evicted first (ours)", min=2
    )
    min_tries: int = integer(3, "tries before an arm can be retired (ours)", min=1)
    max_retired: int = integer(
        256, "retired arms remembered per skill, oldest forgotten first (ours)", min=0
    )
    max_depth: int = integer(
        16,
        "nesting depth cap of skill execution (ours; Mining's chain is 8 deep, and a "
        "stand-in literal of a learned condition can add levels)",
        min=1,
    )
    success_model: str = choice(
        "svm", SUCCESS_MODELS, "P(success | s) per arm: the paper's RBF SVM + Platt"
    )
    p_random: float = number(
        0.3, "probability of a random primitive at a training decision (ours)", min=0.0, max=1.0
    )
    train_steps: int = integer(5000, "primitive steps of one training run (paper: 5,000)", min=0)
    until_learned: bool = flag(
        False,
        "training stops once the learned conditions held still for stable_steps "
        "and every goal effect's action is known; train_steps is the hard cap",
    )
    stable_steps: int = integer(
        300, "until_learned: steps without a change of any learned condition", min=25
    )
    eval_frontier: bool = flag(
        True,
        "evaluation (greedy): a skill does not rerun a primitive from a state it failed "
        "from: it tests one where no failure rules it out, or reaches such a state "
        "first (exploration.frontier)",
    )
    frontier_batch: int = integer(
        4,
        "frontier: before testing a never-working action, reach features new to it "
        "(off at all its failures), each one known-working step away, until this many "
        "are on: one failure rules them all out (0 = off)",
        min=0,
    )
    greedy_eval: bool = flag(
        True,
        "evaluation with gamma = 0, no refinement, no probes (ours); the skill "
        "server's executions in mode DEFAULT too",
    )
    train_episode_length: int = integer(
        60, "training steps between world resets; 0 = the episode length (ours)", min=0
    )
    early_stop: bool = flag(True, "stop an arm once the skill's effect holds (ours)")
    trim_tail: bool = flag(True, "windows end where the effect first appeared (ours)")
    keep_initial_arms: bool = flag(True, "primitive arms are never retired or evicted (ours)")
    count_windows: bool = flag(
        True, "a window's observation counts as a success of its arm (paper)"
    )
    skip_noops: bool = flag(True, "elements that changed nothing leave no trace entry (ours)")
    max_idle: int = integer(12, "do-nothing skill calls before pursue gives up (ours)", min=1)
    # ---- the success model's numbers
    min_fit_samples: int = integer(
        8, "samples (both classes) before a model replaces the counts", min=2
    )
    refit_growth: float = number(
        1.5, "refit when the dataset grew by this factor", min=1.0, min_open=True
    )
    dataset_cap: int = integer(256, "reservoir size of each (skill, arm) dataset", min=4)
    state_memory: int = integer(
        64, "recent states for an arm's marginal success probability", min=1
    )
    svm_c: float = number(1.0, "SVM regularisation C", min=0.0, min_open=True)
    logistic_c: float = number(
        1.0, "logistic regression inverse regularisation C", min=0.0, min_open=True
    )
    # ---- mep_plus mechanisms (each measured in docs/learner.md; all off in MepConfig.paper())
    observed_skills: bool = flag(
        False, "a skill for every observed effect, noise included (paper reading)"
    )
    clean_traces: bool = flag(True, "failed elements end a window; noise makes no arm")
    intended_only: bool = flag(
        True, "arms only for the known effects of the window's last primitive"
    )
    length_by_steps: bool = flag(True, "||arm|| in eq. (5) is the arm's mean primitive steps")
    learn_primitives: bool = flag(
        True, "every execution of a primitive trains its primitive arms' models"
    )
    conditions: bool = flag(
        True, "learn each primitive's precondition (AND/OR set cover); run it when it holds"
    )
    condition_noise: float = number(
        0.2, "share of contrary samples a condition literal may have", min=0.0, max=0.5
    )
    reachable_ties: bool = flag(
        True,
        "a condition fit breaks ties between literals that explain the samples alike "
        "towards features some action was seen to set (not one only noise turned on)",
    )
    repair: bool = flag(
        True, "when the condition fails, run [skills of the missing literals..., action]"
    )
    repair_max: int = integer(6, "most prerequisites of a repaired arm", min=1)
    protect_repairs: bool = flag(
        True,
        "a condition-built arm is not retired while its condition stands, "
        "and is re-admitted when the condition builds it again",
    )
    probe: float = number(
        1.0,
        "when not greedy (training), chance of running a primitive whose condition "
        "hypotheses disagree on the state (data that separates them)",
        min=0.0,
        max=1.0,
    )
    explore_primitives: bool = flag(
        True,
        "a random training step tries an action whose outcome is still open here "
        "(never a no-op, never one known to fail); see exploration.py",
    )
    consumed_prior: bool = flag(
        True,
        "before an action ever worked, presume it needs every feature it consumes "
        "(an effect f := 0 reads as f == 1 required) until failures refute it",
    )
    skip_covered: bool = flag(
        True,
        "an action that never worked is not tried where every feature on was on at one "
        "of its failures (none is its parent): probes and random steps skip it, a skill "
        "takes the frontier step instead (exploration.frontier)",
    )
    avoid_failed: bool = flag(
        True,
        "training: an arm that failed from exactly this state (and never worked from "
        "it) is not chosen from it again while another arm has not failed there",
    )
    goal_share: float = number(
        0.3,
        "training: share of skill targets on the world's goal effects (when it names "
        "a goal) once goal_after of the budget is spent",
        min=0.0,
        max=1.0,
    )
    goal_after: float = number(
        0.5,
        "training: the share of the step budget after which goal_share applies",
        min=0.0,
        max=1.0,
    )
    goal_tests: bool = flag(
        True,
        "training: before each decision, run an action the goal may need whose outcome "
        "here is open: its learned condition holds but the samples do not settle it, or "
        "frontier_batch features new to it are on and it never worked or its condition "
        "says no (exploration.goal_test)",
    )
    goal_test_depth: int = integer(
        2, "goal_tests: condition levels below the goal's producers (exploration.goal_chain)", min=0
    )
    untried_after: float = number(
        0.5,
        "goal_tests: once this share of the budget is spent, a goal action that "
        "never worked brings the producers of its candidate parents (features off "
        "at all its failures) into the goal chain (exploration.goal_chain; 1 = never)",
        min=0.0,
        max=1.0,
    )
    prefer_working: float = number(
        0.85,
        "training: at a random primitive step, chance of an action known to work "
        "here (it moves the state on) over one whose outcome is open there: tests "
        "at richer states say more (exploration.choose_primitive, docs/learner.md)",
        min=0.0,
        max=1.0,
    )
    plan_goals: bool = flag(
        True,
        "a goal's next literal is the one the first action of the shortest plan over the "
        "learned model serves (re-planned after every skill call), that action run by its "
        "skill; goal order where the model has no plan (mep_ros.core.model_plan)",
    )
    plan_support: int = integer(
        PLAN_SUPPORT,
        "plan_goals: an action's learned condition is planned over once it worked this "
        "often (fewer: unknown to the plan, whose skill then decides)",
        min=1,
    )
    goal_probes: float = number(
        0.5,
        "training: at a decision, chance of following the shortest optimistic plan to "
        "the goal (untested actions presumed to work wherever no failure rules them "
        "out) up to its first action that needs a test, then testing it "
        "(learner/optimism.py; 0 = off)",
        min=0.0,
        max=1.0,
    )
    frontier: float = number(
        0.0,
        "at a random training step, chance of testing an action that never "
        "worked where no failure rules it out, or reaching such a state first",
        min=0.0,
        max=1.0,
    )

    @classmethod
    def paper(cls) -> MepConfig:
        """The paper's mechanisms as we read them (``mep``): every ``mep_plus`` mechanism off."""
        return cls(
            observed_skills=True,
            clean_traces=False,
            intended_only=False,
            length_by_steps=False,
            learn_primitives=False,
            conditions=False,
            repair=False,
            protect_repairs=False,
            probe=0.0,
            explore_primitives=False,
            frontier=0.0,
            eval_frontier=False,
            frontier_batch=0,
            consumed_prior=False,
            avoid_failed=False,
            skip_covered=False,
            goal_share=0.0,
            goal_tests=False,
            max_depth=4,
            train_episode_length=0,
            prefer_working=0.0,
            untried_after=1.0,
            reachable_ties=False,
            plan_goals=False,
            goal_probes=0.0,
        )

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """Every field with its default, allowed values (in words, and as ``min``/``max`` or
        ``choices``) and use.

        See :func:`mep_ros.core.params.describe` (an open bound, ``delta < 1``, is only in the
        words).
        """
        return describe(cls)

    def to_dict(self) -> dict[str, Any]:
        """All fields as a JSON-able dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> MepConfig:
        """A config from a mapping; unknown keys raise :class:`ConfigError` naming them.

        ROS parameters and JSON give floats for ints sometimes: integral floats are accepted for int
        fields.
        """
        return from_mapping(cls, d)

    def replace(self, **changes: Any) -> MepConfig:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


#: The named learners: ``mep_plus`` (ours, the default ``MepConfig()``) and ``mep`` (the paper's
#: reading).
VARIANTS: dict[str, MepConfig] = {"mep_plus": MepConfig(), "mep": MepConfig.paper()}

#: mep_plus with one mechanism removed (or the paper's value restored), for the ablation in
#: docs/learner.md; registered as experiment methods ``mep_plus-<name>``.
ABLATIONS: dict[str, MepConfig] = {
    "no_conditions": MepConfig(conditions=False, repair=False, protect_repairs=False, probe=0.0),
    "no_repair": MepConfig(repair=False),
    "no_protect": MepConfig(protect_repairs=False),
    "no_probe": MepConfig(probe=0.0),
    "no_explore_primitives": MepConfig(explore_primitives=False),
    "frontier": MepConfig(frontier=1.0),
    "no_eval_frontier": MepConfig(eval_frontier=False),
    "no_consumed_prior": MepConfig(consumed_prior=False),
    "no_avoid_failed": MepConfig(avoid_failed=False),
    "no_skip_covered": MepConfig(skip_covered=False),
    "no_frontier_batch": MepConfig(frontier_batch=0),
    "no_goal_share": MepConfig(goal_share=0.0),
    "no_goal_tests": MepConfig(goal_tests=False),
    "goal_test_depth0": MepConfig(goal_test_depth=0),
    "no_prefer_working": MepConfig(prefer_working=0.0),
    "no_untried_parents": MepConfig(untried_after=1.0),
    "no_reachable_ties": MepConfig(reachable_ties=False),
    "no_plan_goals": MepConfig(plan_goals=False),
    "no_goal_probes": MepConfig(goal_probes=0.0),
    "plan_support1": MepConfig(plan_support=1),
    "plan_support10": MepConfig(plan_support=10),
    "no_clean_traces": MepConfig(clean_traces=False),
    "no_intended_only": MepConfig(intended_only=False),
    "no_length_by_steps": MepConfig(length_by_steps=False),
    "no_learn_primitives": MepConfig(learn_primitives=False),
    "observed_skills": MepConfig(observed_skills=True),
    "world_episodes": MepConfig(train_episode_length=0),
    "depth4": MepConfig(max_depth=4),
}

#: Readings of the paper's Section 3 tried for ``mep`` (MepConfig.paper() with one choice changed),
#: registered as experiment methods ``mep-<name>``; their Mining results are in docs/learner.md.
PAPER_READINGS: dict[str, MepConfig] = {
    "known_skills": MepConfig.paper().replace(observed_skills=False),
    "no_window_counts": MepConfig.paper().replace(count_windows=False),
    "keep_tails": MepConfig.paper().replace(trim_tail=False),
    "logistic": MepConfig.paper().replace(success_model="logistic"),
    "explore_eval": MepConfig.paper().replace(greedy_eval=False),
    "gamma0.1": MepConfig.paper().replace(gamma=0.1),
    "depth12_ep60": MepConfig.paper().replace(max_depth=12, train_episode_length=60),
}
