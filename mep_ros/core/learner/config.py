"""The learner's settings: one frozen dataclass whose every field declares its range and default once.

``MepConfig()`` is ``mep_plus``, the learner the skill server runs by default;
:meth:`MepConfig.paper` is the paper's reading (``mep``). Every field carries its allowed range
(or choices) in its metadata, and :meth:`MepConfig.__post_init__` validates all of them from that
one declaration, with errors naming the parameter, the value given and what is allowed.
:meth:`MepConfig.from_dict` / :meth:`MepConfig.to_dict` carry it through ROS parameters and the
library file. See ``docs/learner.md`` for what each mechanism does and what it measured.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError, clip

#: Names of the success models :func:`mep_ros.core.learner.models.make_model` understands.
SUCCESS_MODELS = ("svm", "logistic", "beta")
INF = math.inf


def _num(default: float, lo: float, hi: float, doc: str, lo_open: bool = False, hi_open: bool = False) -> Any:
    return field(default=default, metadata={"kind": "float", "range": (lo, hi, lo_open, hi_open), "doc": doc})


def _int(default: int, lo: int, doc: str, hi: int | None = None) -> Any:
    return field(default=default, metadata={"kind": "int", "range": (lo, hi), "doc": doc})


def _bool(default: bool, doc: str) -> Any:
    return field(default=default, metadata={"kind": "bool", "doc": doc})


def _choice(default: str, choices: tuple[str, ...], doc: str) -> Any:
    return field(default=default, metadata={"kind": "choice", "choices": choices, "doc": doc})


@dataclass(frozen=True)
class MepConfig:
    """Settings of a :class:`~mep_ros.core.learner.agent.MepAgent`; the defaults are ``mep_plus``.

    The paper's settings are ``epsilon=0.2`` (refinement), ``delta=0.1`` (retirement) and 5,000
    training steps; everything else is our reading (see ``docs/learner.md``).
    """

    # ---- the paper's mechanisms (Section 3) and their numbers
    gamma: float = _num(0.5, 0.0, INF, "UCB exploration weight of eq. (5) (the paper gives no number)")
    epsilon: float = _num(0.2, 0.0, 1.0, "probability of refining (randomly pruning) the selected arm (paper: 0.2)")
    delta: float = _num(0.1, 0.0, 1.0, "retirement threshold on an arm's marginal success (paper: 0.1)",
                        hi_open=True)
    max_arm_length: int = _int(6, 1, "longest arm cut from a trace window (ours)")
    max_arms: int = _int(64, 2, "most arms per skill; the lowest-UCB arm is evicted first (ours)")
    min_tries: int = _int(3, 1, "tries before an arm can be retired (ours)")
    max_retired: int = _int(256, 0, "retired arms remembered per skill, oldest forgotten first (ours)")
    max_depth: int = _int(12, 1, "nesting depth cap of skill execution (ours; Mining's chain is 8 deep)")
    success_model: str = _choice("svm", SUCCESS_MODELS, "P(success | s) per arm: the paper's RBF SVM + Platt")
    p_random: float = _num(0.3, 0.0, 1.0, "probability of a random primitive at a training decision (ours)")
    train_steps: int = _int(5000, 0, "primitive steps of one training run (paper: 5,000)")
    until_learned: bool = _bool(False, "training stops once the learned conditions held still for stable_steps "
                                       "and every goal effect's action is known; train_steps is the hard cap")
    stable_steps: int = _int(300, 25, "until_learned: steps without a change of any learned condition")
    eval_frontier: bool = _bool(True, "pursue: when a goal effect's skill failed and no action setting it ever "
                                      "worked, test one where no failure rules it out (or reach such a state)")
    greedy_eval: bool = _bool(True, "evaluation with gamma = 0, no refinement, no probes (ours); the skill "
                                      "server's executions in mode DEFAULT too")
    train_episode_length: int = _int(60, 0, "training steps between world resets; 0 = the episode length (ours)")
    early_stop: bool = _bool(True, "stop an arm once the skill's effect holds (ours)")
    trim_tail: bool = _bool(True, "windows end where the effect first appeared (ours)")
    keep_initial_arms: bool = _bool(True, "primitive arms are never retired or evicted (ours)")
    count_windows: bool = _bool(True, "a window's observation counts as a success of its arm (paper)")
    skip_noops: bool = _bool(True, "elements that changed nothing leave no trace entry (ours)")
    max_idle: int = _int(12, 1, "do-nothing skill calls before pursue gives up (ours)")
    # ---- the success model's numbers
    min_fit_samples: int = _int(8, 2, "samples (both classes) before a model replaces the counts")
    refit_growth: float = _num(1.5, 1.0, INF, "refit when the dataset grew by this factor", lo_open=True)
    dataset_cap: int = _int(256, 4, "reservoir size of each (skill, arm) dataset")
    state_memory: int = _int(64, 1, "recent states for an arm's marginal success probability")
    svm_c: float = _num(1.0, 0.0, INF, "SVM regularisation C", lo_open=True)
    logistic_c: float = _num(1.0, 0.0, INF, "logistic regression inverse regularisation C", lo_open=True)
    # ---- mep_plus mechanisms (each measured in docs/learner.md; all off in MepConfig.paper())
    observed_skills: bool = _bool(False, "a skill for every observed effect, noise included (paper reading)")
    clean_traces: bool = _bool(True, "failed elements end a window; noise makes no arm")
    intended_only: bool = _bool(True, "arms only for the known effects of the window's last primitive")
    length_by_steps: bool = _bool(True, "||arm|| in eq. (5) is the arm's mean primitive steps")
    learn_primitives: bool = _bool(True, "every execution of a primitive trains its primitive arms' models")
    conditions: bool = _bool(True, "learn each primitive's precondition (AND/OR set cover); run it when it holds")
    condition_noise: float = _num(0.2, 0.0, 0.5, "share of contrary samples a condition literal may have")
    repair: bool = _bool(True, "when the condition fails, run [skills of the missing literals..., action]")
    repair_max: int = _int(6, 1, "most prerequisites of a repaired arm")
    protect_repairs: bool = _bool(True, "a condition-built arm is not retired while its condition stands, "
                                        "and is re-admitted when the condition builds it again")
    probe: float = _num(1.0, 0.0, 1.0, "when not greedy (training), chance of running a primitive whose condition "
                                        "hypotheses disagree on the state (data that separates them)")
    explore_primitives: bool = _bool(True, "a random training step tries an action whose outcome is still open here "
                                           "(never a no-op, never one known to fail); see exploration.py")
    frontier: float = _num(0.0, 0.0, 1.0, "at a random training step, chance of testing an action that never "
                                           "worked where no failure rules it out, or reaching such a state first")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _check(f, getattr(self, f.name))

    @classmethod
    def paper(cls) -> MepConfig:
        """The paper's mechanisms as we read them (``mep``): every ``mep_plus`` mechanism off."""
        return cls(observed_skills=True, clean_traces=False, intended_only=False, length_by_steps=False,
                   learn_primitives=False, conditions=False, repair=False, protect_repairs=False, probe=0.0,
                   explore_primitives=False, frontier=0.0, eval_frontier=False, max_depth=4, train_episode_length=0)

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """Every field with its default, allowed values (in words, and as ``min``/``max`` or ``choices``) and use.

        ``min``/``max`` are the closed bounds (None: unbounded); an open bound (``delta < 1``) is
        only in the words, and :meth:`__post_init__` checks it.
        """
        out = []
        for f in dataclasses.fields(cls):
            m = dict(f.metadata)
            lo, hi = (m["range"][0], m["range"][1]) if "range" in m else (None, None)
            out.append({"name": f.name, "default": f.default, "allowed": _allowed(m), "doc": m.get("doc", ""),
                        "min": lo, "max": None if hi == INF else hi, "choices": tuple(m.get("choices", ()))})
        return out

    def to_dict(self) -> dict[str, Any]:
        """All fields as a JSON-able dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> MepConfig:
        """A config from a mapping; unknown keys raise :class:`ConfigError` naming them."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"MepConfig: expected a mapping, got {type(d).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - set(fields))
        if unknown:
            raise ConfigError(f"MepConfig: unknown field(s) {', '.join(map(str, unknown))}; "
                              f"known: {', '.join(sorted(fields))}")
        kw = dict(d)
        # ROS parameters and JSON give floats for ints sometimes; accept integral floats for int fields
        for name, v in kw.items():
            kind = fields[name].metadata.get("kind")
            if kind == "int" and isinstance(v, float) and v.is_integer():
                kw[name] = int(v)
            elif kind == "float" and isinstance(v, int) and not isinstance(v, bool):
                kw[name] = float(v)
        return cls(**kw)

    def replace(self, **changes: Any) -> MepConfig:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


def _allowed(m: Mapping[str, Any]) -> str:
    kind = m.get("kind")
    if kind == "bool":
        return "true or false"
    if kind == "choice":
        return "one of " + ", ".join(m["choices"])
    if kind == "int":
        lo, hi = m["range"]
        return f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
    lo, hi, lo_open, hi_open = m["range"]
    return f"a number in {'(' if lo_open else '['}{lo}, {hi}{')' if hi_open or hi == INF else ']'}"


def _check(f: dataclasses.Field, v: Any) -> None:
    m = f.metadata
    kind = m.get("kind")
    bad = False
    if kind == "bool":
        bad = not isinstance(v, bool)
    elif kind == "choice":
        bad = v not in m["choices"]
    elif kind == "int":
        lo, hi = m["range"]
        bad = isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi)
    elif kind == "float":
        lo, hi, lo_open, hi_open = m["range"]
        bad = (isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(float(v))
               or v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi) or (hi == INF and v == INF))
    if bad:
        raise ConfigError(f"MepConfig.{f.name}: got {clip(v)}; allowed: {_allowed(m)} (default {f.default!r})")


#: The named learners: ``mep_plus`` (ours, the default ``MepConfig()``) and ``mep`` (the paper's reading).
VARIANTS: dict[str, MepConfig] = {"mep_plus": MepConfig(), "mep": MepConfig.paper()}

#: mep_plus with one mechanism removed (or the paper's value restored), for the ablation in docs/learner.md;
#: registered as experiment methods ``mep_plus-<name>``.
ABLATIONS: dict[str, MepConfig] = {
    "no_conditions": MepConfig(conditions=False, repair=False, protect_repairs=False, probe=0.0),
    "no_repair": MepConfig(repair=False),
    "no_protect": MepConfig(protect_repairs=False),
    "no_probe": MepConfig(probe=0.0),
    "no_explore_primitives": MepConfig(explore_primitives=False),
    "frontier": MepConfig(frontier=1.0),
    "no_eval_frontier": MepConfig(eval_frontier=False),
    "no_clean_traces": MepConfig(clean_traces=False),
    "no_intended_only": MepConfig(intended_only=False),
    "no_length_by_steps": MepConfig(length_by_steps=False),
    "no_learn_primitives": MepConfig(learn_primitives=False),
    "observed_skills": MepConfig(observed_skills=True),
    "world_episodes": MepConfig(train_episode_length=0),
    "depth4": MepConfig(max_depth=4),
}

#: Readings of the paper's Section 3 tried for ``mep`` (MepConfig.paper() with one choice changed), registered as
#: experiment methods ``mep-<name>``; their Mining results are in docs/learner.md.
PAPER_READINGS: dict[str, MepConfig] = {
    "known_skills": MepConfig.paper().replace(observed_skills=False),
    "no_window_counts": MepConfig.paper().replace(count_windows=False),
    "keep_tails": MepConfig.paper().replace(trim_tail=False),
    "logistic": MepConfig.paper().replace(success_model="logistic"),
    "explore_eval": MepConfig.paper().replace(greedy_eval=False),
    "gamma0.1": MepConfig.paper().replace(gamma=0.1),
    "depth12_ep60": MepConfig.paper().replace(max_depth=12, train_episode_length=60),
}
