"""Robot files (YAML), loaded and checked: a robot's topics, services and actions as an MEP world.

A robot file::

    version: 1
    name: tabletop                    # a ROS-name-safe token (the world's name)
    description: ...                  # optional
    features:                         # each a boolean read from a topic
      - name: gripper_open
        topic: gripper/open           # relative names follow the bridge's namespace
        type: std_msgs/msg/Bool       # any installed message type
        field: data                   # field path: a.b[2].c (default: data)
        predicate: truthy             # truthy | falsy | == V | != V | > T | >= T | < T | <= T
                                      # | in [..] | between [lo, hi]
        stale_after: 1.0              # s without a message -> unknown, acting refused (default 1.0)
        latched: false                # true: a transient-local topic published on change (its last
                                      # value is read)
    actions:                          # each a call of an existing service or action
      - name: open_gripper
        service: gripper/grip         # or  action: arm/move  (exactly one of the two)
        type: std_srvs/srv/SetBool    # an installed service (or action) type
        request: {data: true}         # constant request (or goal:) fields
        timeout: 2.0                  # seconds for the call (default 5)
        effects: {gripper_open: 1}    # the known effect, as in world files (0 | 1)
        settle: 0.3                   # s the effect may take to show in the features (default 0.5)
        success_field: success        # optional: response/result field; false = the robot failed
        allowed: "area_clear == 1"    # optional safety guard: a condition over features, checked
                                      # before calling
    reset:                            # a service, a list of actions, or none
      service: cell/reset
      type: std_srvs/srv/Trigger
    episode_length: 20
    goal: {cup_on_shelf: 1}
    curriculum: [{holding: 1}]        # optional
    training: {steps: 600, minutes: 2, episodes: 10}   # budgets: steps and/or minutes, evaluation
                                      # episodes (until_learned: true stops earlier once learned)
                                      # (and variant: the skill server's learner variant, e.g. mep)
    start: [python, ../../examples/tabletop_robot.py]   # optional: how ``mep run --robot``
                                      # starts the robot (a simulator, a demo); leave it out for a
                                      # robot that is already up

Only the strict safe loader is used (:mod:`mep_ros.core.strict_yaml`, as for world files: no
aliases, merge keys, tags or duplicate keys) and no ROS type is imported here: the types and field
paths are checked against the installed interfaces when the bridge starts
(:mod:`mep_ros.ros.robot.resolve`). Every problem raises :class:`RobotFileError` naming the file,
the entry and the field (each field's check: :mod:`mep_ros.core.robot_fields`). The result is a
:class:`~mep_ros.core.robot_spec.RobotSpec`; the running robot's state is
:mod:`mep_ros.core.robot_state`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .conditions import compile_dnf, parse_condition
from .errors import WorldFileError, clip
from .file_checks import (
    built,
    check_header,
    goals,
    named_entries,
    read_text,
)
from .robot_fields import (
    RobotFileError,
    call_spec,
    err,
    is_number,
    parse_field_path,
    parse_predicate,
    ros_name,
    ros_type,
    seconds,
    unit_effects,
)
from .robot_spec import ActionSpec, FeatureSpec, ResetSpec, RobotSpec, Training
from .strict_yaml import parse_document

SCHEMA_VERSION = 1
MAX_FILE_BYTES = 1024 * 1024
_TOP_KEYS = {
    "version",
    "name",
    "description",
    "features",
    "actions",
    "reset",
    "episode_length",
    "goal",
    "curriculum",
    "training",
    "start",
}
_FEATURE_KEYS = {
    "name",
    "topic",
    "type",
    "field",
    "predicate",
    "stale_after",
    "latched",
    "description",
}
_ACTION_KEYS = {
    "name",
    "service",
    "action",
    "type",
    "request",
    "goal",
    "timeout",
    "effects",
    "settle",
    "success_field",
    "allowed",
    "description",
}
_RESET_KEYS = {"service", "type", "request", "timeout", "settle", "actions"}
_TRAINING_KEYS = {"steps", "minutes", "episodes", "seed", "variant", "until_learned"}


def robot_from_dict(data: Any, source: str = "<memory>") -> RobotSpec:
    """Build and validate a :class:`RobotSpec` from the parsed YAML mapping (raises
    :class:`RobotFileError`)."""
    return built(_robot_from_dict, data, source, RobotFileError)


def _robot_from_dict(data: Any, src: str) -> RobotSpec:
    name, description = check_header(
        data,
        src,
        "robot",
        RobotFileError,
        _TOP_KEYS,
        ("name", "features", "actions", "goal"),
        SCHEMA_VERSION,
    )

    features: list[FeatureSpec] = []
    index: dict[str, int] = {}
    for fname, where, f in named_entries(
        data["features"], src, "feature", _FEATURE_KEYS, "name, topic, type", RobotFileError
    ):
        for key in ("topic", "type"):
            if key not in f:
                raise err(where, f"missing required field {key!r}")
        topic = ros_name(f["topic"], f"{where}.topic")
        typ = ros_type(f["type"], ("msg",), f"{where}.type")
        ftext = f.get("field", "data")
        path = parse_field_path(ftext, f"{where}.field")
        pred = parse_predicate(f.get("predicate"), f"{where}.predicate")
        stale = seconds(f.get("stale_after"), f"{where}.stale_after", 1.0)
        latched = f.get("latched", False)
        if not isinstance(latched, bool):
            raise err(f"{where}.latched", f"expected true or false, got {clip(latched)}")
        index[fname] = len(features)
        features.append(FeatureSpec(fname, topic, typ, path, ftext, pred, stale, latched))

    actions: list[ActionSpec] = []
    for aname, where, a in named_entries(
        data["actions"],
        src,
        "action",
        _ACTION_KEYS,
        "name, service or action, type, effects",
        RobotFileError,
    ):
        if "effects" not in a:
            raise err(
                where, "missing required field 'effects' (the known effect, e.g. {holding: 1})"
            )
        effects = unit_effects(a["effects"], index, f"{where}.effects")
        call = call_spec(a, where, _ACTION_KEYS)
        allowed = dnf = None
        text = ""
        if a.get("allowed") is not None:
            allowed = parse_condition(a["allowed"], f"{where}.allowed")
            try:
                dnf = compile_dnf(allowed, index, f"{where}.allowed")
            except WorldFileError as e:
                raise RobotFileError(str(e)) from None
            text = str(allowed)
        actions.append(ActionSpec(aname, call, effects, allowed, dnf, text))

    reset = _reset(data.get("reset"), {a.name: i for i, a in enumerate(actions)}, f"{src}: reset")
    ep = data.get("episode_length", 20)
    if isinstance(ep, bool) or not isinstance(ep, int) or not 0 < ep <= 1_000_000:
        raise err(f"{src}: episode_length", f"expected a positive integer, got {ep!r}")
    goal, curriculum = goals(data, index, src, RobotFileError)
    training = _training(data.get("training"), f"{src}: training")
    start = data.get("start") or []
    if isinstance(start, str):
        start = start.split()
    if not isinstance(start, list) or not all(isinstance(x, str) and x for x in start):
        raise err(
            f"{src}: start",
            f"expected a command as a list of words, e.g. [python, robot.py], got {start!r}",
        )
    return RobotSpec(
        name,
        src,
        tuple(features),
        tuple(actions),
        reset,
        ep,
        goal,
        curriculum,
        training,
        description,
        tuple(start),
    )


def _reset(node: Any, actions: Mapping[str, int], where: str) -> ResetSpec:
    if node is None or node == "none":
        return ResetSpec()
    if isinstance(node, list):
        node = {"actions": node}
    if not isinstance(node, Mapping):
        raise err(
            where,
            f"expected none, a list of action names, or a mapping with 'service', got {node!r}",
        )
    extra = set(map(str, node)) - _RESET_KEYS
    if extra:
        raise err(
            where,
            f"unknown field(s) {clip(sorted(map(str, extra)))}; allowed: {sorted(_RESET_KEYS)}",
        )
    if "actions" in node:
        if "service" in node or "action" in node:
            raise err(where, "either 'actions' or a 'service', not both")
        items = node["actions"]
        if not isinstance(items, list) or not items:
            raise err(
                f"{where}.actions", f"expected a non-empty list of action names, got {items!r}"
            )
        out = []
        for k, n in enumerate(items):
            if n not in actions:
                raise err(
                    f"{where}.actions[{k}]", f"unknown action {n!r}; actions: {', '.join(actions)}"
                )
            out.append(actions[n])
        return ResetSpec(actions=tuple(out))
    if "service" not in node:
        raise err(where, "needs 'service' (and 'type') or 'actions'")
    return ResetSpec(call=call_spec(node, where, _RESET_KEYS))


def _training(node: Any, where: str) -> Training:
    if node is None:
        return Training()
    if not isinstance(node, Mapping):
        raise err(where, f"expected a mapping with steps, minutes, episodes; got {node!r}")
    extra = set(map(str, node)) - _TRAINING_KEYS
    if extra:
        raise err(
            where,
            f"unknown field(s) {clip(sorted(map(str, extra)))}; allowed: {sorted(_TRAINING_KEYS)}",
        )
    vals = {}
    for key, lo in (("steps", 0), ("episodes", 0), ("seed", 0)):
        v = node.get(key, getattr(Training, key))
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise err(f"{where}.{key}", f"expected a non-negative integer, got {v!r}")
        vals[key] = v
    minutes = node.get("minutes", 0.0)
    if not is_number(minutes) or minutes < 0:
        raise err(f"{where}.minutes", f"expected a non-negative number of minutes, got {minutes!r}")
    if vals["steps"] == 0 and minutes == 0:
        raise err(where, "give a budget: steps > 0 or minutes > 0")
    from .learner import VARIANTS

    variant = node.get("variant", "")
    if variant != "" and variant not in VARIANTS:
        raise err(
            f"{where}.variant",
            f"unknown learner variant {variant!r}; variants: {', '.join(VARIANTS)}",
        )
    until = node.get("until_learned", False)
    if not isinstance(until, bool):
        raise err(f"{where}.until_learned", f"expected true or false, got {until!r}")
    return Training(
        vals["steps"], float(minutes), vals["episodes"], vals["seed"], str(variant), until
    )


def start_command(spec: RobotSpec) -> list[str]:
    """The robot file's ``start`` command: ``python`` is this interpreter, a relative path that
    exists next to the robot file is taken from there (so the file works from any directory). Empty
    when the robot is already up."""
    if not spec.start:
        return []
    import sys

    base = Path(spec.source).resolve().parent
    out = []
    for i, word in enumerate(spec.start):
        if i == 0 and word in ("python", "python3"):
            out.append(sys.executable)
        elif not os.path.isabs(word) and (base / word).exists():
            out.append(str((base / word).resolve()))
        else:
            out.append(word)
    return out


def robot_from_text(text: str, source: str = "<memory>") -> RobotSpec:
    """Parse robot YAML text (the strict safe loader of world files too: no aliases, merge keys,
    tags or duplicate keys) and validate it."""
    return robot_from_dict(parse_document(text, source, "robot", RobotFileError), source)


def load_robot(path: str | os.PathLike[str]) -> RobotSpec:
    """Load and validate the robot file at ``path``."""
    p = Path(path)
    return robot_from_text(read_text(p, MAX_FILE_BYTES, "robot", RobotFileError), str(p))


__all__ = [
    "MAX_FILE_BYTES",
    "SCHEMA_VERSION",
    "RobotFileError",
    "load_robot",
    "parse_field_path",
    "parse_predicate",
    "robot_from_dict",
    "robot_from_text",
    "start_command",
]
