"""The fields of a robot file, one check each: names, types, field paths, predicates, calls.

Every check raises :class:`RobotFileError` naming where the value is (``where``) and what is wrong;
the file as a whole is read by :mod:`mep_ros.core.robot_file`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

from .errors import WorldFileError, clip
from .file_checks import binary_mapping
from .robot_spec import CallSpec, Predicate
from .strict_yaml import parse_document

#: a ROS topic or service name as written in a robot file (relative or absolute, '~' not allowed)
_ROS_NAME = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")
#: an interface type name: package/msg/Type (``srv`` and ``action`` for calls)
_TYPE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)/(msg|srv|action)/([A-Z][A-Za-z0-9]*)$")
#: a field path: a.b[2].c
#: the longest field path a robot file may give, and the most digits of one index in it (an int of
#: 5,000 : digits is past Python's int-from-text limit: it raised a ValueError traceback)
MAX_FIELD_PATH = 1000
MAX_INDEX_DIGITS = 18
_PATH_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")

_OPS = ("==", "!=", ">=", "<=", ">", "<", "in", "between")


class RobotFileError(WorldFileError):
    """A robot file is malformed: bad YAML, a missing field, an unknown name or type, a bad
    value."""


def err(where: str, msg: str) -> RobotFileError:
    return RobotFileError(f"{where}: {msg}")


# ----------------------------------------------------------------------------------- predicates
def parse_predicate(node: Any, where: str) -> Predicate:
    """``truthy``, ``falsy`` or ``OP VALUE`` (VALUE read as YAML: numbers, true/false, strings,
    lists)."""
    if node is None:
        return Predicate("truthy")
    if not isinstance(node, str):
        raise err(
            where,
            f"expected a string such as 'truthy', '== 1', '> 0.5', 'in [a, b]', got {clip(node)}",
        )
    text = node.strip()
    if text in ("truthy", "falsy"):
        return Predicate(text)
    for op in _OPS:
        if text.startswith(op):
            rest = text[len(op) :].strip()
            break
    else:
        raise err(
            where,
            f"unknown predicate {clip(node)}; expected truthy, falsy or one of {', '.join(_OPS)} "
            "and a value",
        )
    if not rest:
        raise err(where, f"predicate {clip(node)}: missing the value after {op!r}")
    try:
        arg = parse_document(rest, where, "robot", RobotFileError)
    except RobotFileError as e:
        raise err(
            where,
            f"predicate {clip(node)}: cannot read the value {clip(rest)} "
            f"({str(e).rsplit(': ', 1)[-1]})",
        ) from None
    if op in ("in",):
        if not isinstance(arg, list) or not arg:
            raise err(
                where, f"predicate {clip(node)}: 'in' needs a non-empty list, e.g. 'in [1, 2]'"
            )
        return Predicate(op, tuple(arg))
    if op == "between":
        if (
            not isinstance(arg, list)
            or len(arg) != 2
            or not all(is_number(x) for x in arg)
            or not arg[0] <= arg[1]
        ):
            raise err(
                where,
                f"predicate {clip(node)}: 'between' needs [low, high] numbers with low <= high",
            )
        return Predicate(op, (float(arg[0]), float(arg[1])))
    if op in (">", ">=", "<", "<="):
        if not is_number(arg):
            raise err(where, f"predicate {clip(node)}: {op!r} needs a number, got {clip(arg)}")
        return Predicate(op, float(arg))
    if isinstance(arg, (list, dict)):
        raise err(where, f"predicate {clip(node)}: {op!r} needs a single value, got {clip(arg)}")
    return Predicate(op, arg)


def is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


# ----------------------------------------------------------------------------------- parsing
def ros_name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not _ROS_NAME.match(value):
        raise err(
            where, f"expected a ROS name such as 'gripper/set' or '/arm/move', got {clip(value)}"
        )
    return value


def ros_type(value: Any, kinds: Sequence[str], where: str) -> str:
    m = _TYPE.match(value) if isinstance(value, str) else None
    if m is None or m.group(2) not in kinds:
        shapes = " or ".join(f"'package/{k}/Type'" for k in kinds)
        raise err(where, f"expected an interface type {shapes}, got {clip(value)}")
    return value


def seconds(value: Any, where: str, default: float, allow_zero: bool = False) -> float:
    if value is None:
        return default
    if not is_number(value) or value < 0 or (value == 0 and not allow_zero) or value > 3600:
        raise err(
            where,
            f"expected a number of seconds in {'[0' if allow_zero else '(0'}, 3600], got "
            f"{clip(value)}",
        )
    return float(value)


def parse_field_path(value: Any, where: str) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """``a.b[2].c`` -> ``(("a", ()), ("b", (2,)), ("c", ()))`` (syntax only; types are checked at
    start)."""
    if not isinstance(value, str) or not value:
        raise err(
            where, f"expected a field path such as 'data' or 'position[0]', got {clip(value)}"
        )
    if len(value) > MAX_FIELD_PATH:
        raise err(
            where,
            f"field path {clip(value)} is {len(value)} characters long, more than the "
            f"{MAX_FIELD_PATH} allowed",
        )
    parts = []
    for part in value.split("."):
        m = _PATH_PART.match(part)
        if m is None:
            raise err(
                where, f"bad field path {clip(value)}: {clip(part)} is not 'name' or 'name[index]'"
            )
        indices = re.findall(r"\[(\d+)\]", m.group(2))
        for i in indices:
            if len(i) > MAX_INDEX_DIGITS:
                raise err(
                    where,
                    f"bad field path {clip(value)}: index {clip(i)} has {len(i)} digits, more than "
                    f"the {MAX_INDEX_DIGITS} an array index can have",
                )
        parts.append((m.group(1), tuple(int(i) for i in indices)))
    return tuple(parts)


def unit_effects(node: Any, index: Mapping[str, int], where: str) -> tuple[tuple[int, int], ...]:
    pairs = binary_mapping(
        node,
        index,
        where,
        RobotFileError,
        "feature: 0|1 (the known effect)",
        "a known effect is 0 or 1 on a robot (toggle is not readable back)",
    )
    return tuple((index[f], v) for f, v in pairs)


def constants(node: Any, where: str) -> dict[str, Any]:
    if node is None:
        return {}
    if not isinstance(node, Mapping):
        raise err(where, f"expected a mapping field: constant, got {clip(node)}")
    for k, v in node.items():
        key = str(k) if len(str(k)) <= 80 else clip(str(k), 80)
        parse_field_path(k, f"{where}.{key}")
        if isinstance(v, Mapping):
            raise err(
                f"{where}.{key}",
                "nested mappings are not supported: write the field path, e.g. 'pose.x: 1.0'",
            )
    return dict(node)


def call_spec(node: Mapping[str, Any], where: str, keys: set[str]) -> CallSpec:
    has_srv, has_act = "service" in node, "action" in node
    if has_srv == has_act:
        raise err(where, "needs exactly one of 'service' or 'action' (the robot's call)")
    kind = "service" if has_srv else "action"
    name = ros_name(node[kind], f"{where}.{kind}")
    if "type" not in node:
        raise err(
            where,
            f"missing required field 'type' (the {kind} type, e.g. "
            f"{'std_srvs/srv/Trigger' if has_srv else 'test_msgs/action/Fibonacci'})",
        )
    typ = ros_type(node["type"], ("srv",) if has_srv else ("action",), f"{where}.type")
    const_key = "request" if has_srv else "goal"
    other = "goal" if has_srv else "request"
    if other in node and other in keys:
        raise err(f"{where}.{other}", f"a {kind} takes '{const_key}:' fields, not '{other}:'")
    request = constants(node.get(const_key), f"{where}.{const_key}")
    timeout = seconds(node.get("timeout"), f"{where}.timeout", 5.0)
    settle = seconds(node.get("settle"), f"{where}.settle", 0.5, allow_zero=True)
    sf = node.get("success_field")
    path: tuple = ()
    if sf is not None:
        path = parse_field_path(sf, f"{where}.success_field")
    return CallSpec(kind, name, typ, request, timeout, settle, sf or "", path)
