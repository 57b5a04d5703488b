"""The skill server's parameters, declared once: each with its default, range and description (the
learner's from MepConfig)."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from mep_ros.core.learner import VARIANTS, MepConfig
from mep_ros.core.params import choice, flag, integer, number, specs, text
from mep_ros.ros.process.params import RESULT_TIMEOUT, Param, current
from mep_ros.ros.process.paths import ALLOWED_DIRS_DOC, allowed_dirs, confine

from .values import EVENT_KINDS, StaticParams, event_filter

#: execute_skill feedback rate (read at each execution)
FEEDBACK_PERIOD = Param(
    "feedback_period",
    number(
        0.05,
        "send an execute_skill feedback at most every N seconds (0 = "
        "after every step); the last step's is always sent",
        min=0.0,
        max=3600.0,
    ),
    dynamic=True,
)
#: a train request's wall-time budget (read at each train request; ``mep run --robot`` sets it from
#: the robot file's ``minutes``)
TRAIN_SECONDS = Param(
    "train_seconds",
    number(
        0.0,
        "a train request stops after this many seconds, with stop 'time' (0 = no time budget)",
        min=0.0,
        max=1e7,
    ),
    dynamic=True,
)
#: the learner setting that may change while the node runs (read at each train request)
TRAIN_STEPS = Param(
    "train_steps",
    integer(5000, "primitive steps of a train request that asks for 0", min=1, max=10**7),
    dynamic=True,
)
PARAMS = (
    Param(
        "variant",
        choice(
            "mep_plus",
            tuple(VARIANTS),
            "learner variant giving the defaults of the learner "
            "settings (every MepConfig setting is a parameter too; greedy_eval says what an "
            "execution in mode DEFAULT does)",
        ),
    ),
    Param("seed", integer(0, "seed of the learner's random generator", min=0, max=2**31 - 1)),
    Param(
        "library_path",
        text(
            "",
            "skill library file: loaded at start when present, saved on request, "
            "periodically and on shutdown ('' = none)",
        ),
    ),
    Param("allowed_dirs", text("", ALLOWED_DIRS_DOC)),
    Param(
        "autosave_period",
        number(
            30.0, "save the library every N seconds while it changes (0 = off)", min=0.0, max=1e6
        ),
    ),
    Param(
        "autosave_observations",
        integer(1000, "save after M new steps or transitions (0 = off)", min=0, max=10**9),
    ),
    Param(
        "execute_budget",
        integer(
            0,
            "default primitive step budget of one skill execution (0 = the world's episode length)",
            min=0,
            max=10**6,
        ),
    ),
    Param("act_timeout", number(5.0, "timeout of one world/act call (s)", min=0.01, max=3600.0)),
    Param(
        "outage_timeout",
        number(
            60.0,
            "a training whose step failed (the world did not answer) waits this long "
            "for the world to answer again, then resumes (0 = fail at once)",
            min=0.0,
            max=1e6,
        ),
    ),
    Param(
        "world_timeout",
        number(
            0.0,
            "give up waiting for world/describe after this many seconds (0 = keep trying)",
            min=0.0,
            max=1e6,
        ),
    ),
    Param("introspection", flag(True, "publish service events for the recorder")),
    Param(
        "events",
        text(
            "all",
            "SkillEvents to publish: 'all', 'none' or a comma list of " + ", ".join(EVENT_KINDS),
        ),
    ),
    Param(
        "train_events",
        text(
            "arm_created,arm_refined,arm_retired",
            "SkillEvents to publish during training (same "
            "syntax; the selections and executions of training are ~4 per step)",
        ),
    ),
    Param(
        "library_period",
        number(2.0, "publish skill_server/library at most this often (s)", min=0.0, max=3600.0),
    ),
    Param(
        "peers",
        text(
            "",
            "comma list of other robots' namespaces (e.g. /robot2,/robot3) whose world steps this "
            "server also learns (from their world/history; '' = none: only its own world teaches)",
        ),
    ),
    RESULT_TIMEOUT,
    FEEDBACK_PERIOD,
    TRAIN_SECONDS,
)

#: former parameter names -> the one setting they duplicated (refused when given)
RENAMED = {"greedy": "greedy_eval"}


def learner_params(variant: str) -> list[Param]:
    """One parameter per MepConfig setting: MepConfig's spec of it (its doc naming
    ``MepConfig.<name>``), its default the variant's; ``train_steps`` is :data:`TRAIN_STEPS`
    (dynamic, 1..10^7) with the variant's default."""
    values = VARIANTS[variant].to_dict()
    out = []
    for name, spec in specs(MepConfig).items():
        if name == TRAIN_STEPS.name:
            out.append(
                dataclasses.replace(TRAIN_STEPS, spec=TRAIN_STEPS.spec.with_default(values[name]))
            )
        else:  # (a ROS parameter's type is its default's: a number's default as a float)
            default = spec.check(values[name], f"{variant}.{name}")
            out.append(
                Param(
                    name,
                    dataclasses.replace(
                        spec, default=default, doc=f"{spec.doc} (MepConfig.{name})"
                    ),
                )
            )
    return out


def static_params(p: Mapping[str, Any]) -> StaticParams:
    """The service's static parameters of the declared ones (ConfigError naming a bad one)."""
    allowed = allowed_dirs(p["allowed_dirs"])
    if p["library_path"]:
        confine(p["library_path"], allowed, "parameter library_path")
    return StaticParams(
        p["seed"],
        p["library_path"],
        allowed,
        p["execute_budget"],
        p["outage_timeout"],
        p["library_period"],
        event_filter(p["events"], "events"),
        event_filter(p["train_events"], "train_events"),
        TRAIN_STEPS.spec.max,
    )


class LiveParams:
    """The skill service's dynamic parameters, read from ``node`` at each use (validated):
    ``train_param`` (the variant's :data:`TRAIN_STEPS`), :data:`TRAIN_SECONDS` and
    :data:`FEEDBACK_PERIOD`."""

    def __init__(self, node: Any, train_param: Param) -> None:
        self.node, self.train_param = node, train_param

    def train_steps(self) -> int:
        return int(current(self.node, self.train_param))

    def feedback_period(self) -> float:
        return float(current(self.node, FEEDBACK_PERIOD))

    def train_seconds(self) -> float:
        return float(current(self.node, TRAIN_SECONDS))
