"""A robot file checked against the installed ROS interfaces: types imported by name, field paths,
requests.

:func:`resolve` checks a validated :class:`~mep_ros.core.robot_spec.RobotSpec` against the installed
interfaces (every type imported by name, every field path walked through the type, every constant
request field set) and raises :class:`~mep_ros.core.robot_file.RobotFileError` naming the file,
the entry and the field. The result, a :class:`ResolvedRobot`, is what
:class:`mep_ros.ros.robot.link.RobotLink` runs. Nothing here loads rclpy: message classes are
imported by name (:mod:`mep_ros.ros.robot.interfaces`).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mep_ros.core.robot_file import RobotFileError, parse_field_path
from mep_ros.core.robot_spec import CallSpec, RobotSpec
from mep_ros.ros.robot.interfaces import interface_class

Path = tuple[tuple[str, tuple[int, ...]], ...]

_SEQ = re.compile(r"^sequence<(.+?)(?:,\s*(\d+))?>$")
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")
_PRIMITIVES = {
    "boolean",
    "byte",
    "char",
    "float",
    "double",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "octet",
    "string",
    "wstring",
}


# ------------------------------------------------------------------------------------- types
def import_type(name: str, where: str) -> Any:
    """The class of interface type ``pkg/msg/Type`` (``srv``, ``action``); RobotFileError naming
    ``where``."""
    pkg, kind, typ = name.split("/")
    try:
        cls = interface_class(pkg, kind, typ, parts=False)
    except ImportError:
        raise RobotFileError(
            f"{where}: type {name!r} is not installed (no Python module {pkg}.{kind}; "
            f"install the package that provides {pkg})"
        ) from None
    except AttributeError:
        raise RobotFileError(
            f"{where}: type {name!r} is not installed ({pkg}.{kind} has no {typ})"
        ) from None
    need = {
        "msg": ("get_fields_and_field_types",),
        "srv": ("Request", "Response"),
        "action": ("Goal", "Result", "Feedback"),
    }[kind]
    if not all(hasattr(cls, a) for a in need):
        raise RobotFileError(f"{where}: {name!r} is not a ROS {kind} type")
    return cls


def _nested(t: str) -> str:
    """``std_msgs/Header`` -> ``std_msgs/msg/Header`` (the rosidl field type of a nested
    message)."""
    parts = t.split("/")
    return f"{parts[0]}/msg/{parts[-1]}"


def walk_path(cls: Any, path: Path, text: str, type_name: str, where: str) -> str:
    """Check ``path`` through message class ``cls``; the leaf's rosidl type (RobotFileError naming
    ``where``)."""
    current, shown = cls, type_name
    t = ""
    for k, (attr, indices) in enumerate(path):
        fields = current.get_fields_and_field_types()
        if attr not in fields:
            raise RobotFileError(
                f"{where}: bad field path {text!r}: {shown} has no field {attr!r} "
                f"(fields: {', '.join(fields) or 'none'})"
            )
        t = fields[attr]
        for i in indices:
            m, a = _SEQ.match(t), _ARRAY.match(t)
            if m:
                t = m.group(1)
            elif a:
                if i >= int(a.group(2)):
                    raise RobotFileError(
                        f"{where}: bad field path {text!r}: index {i} out of {attr} ({t})"
                    )
                t = a.group(1)
            else:
                raise RobotFileError(
                    f"{where}: bad field path {text!r}: {attr} is a {t}, not a sequence or array"
                )
        if k < len(path) - 1:
            base = re.sub(r"<\d+>$", "", t)
            if "/" not in base:
                raise RobotFileError(
                    f"{where}: bad field path {text!r}: {attr} is a {t}, it has no fields"
                )
            current, shown = import_type(_nested(base), where), _nested(base)
    return t


def _is_primitive(t: str) -> bool:
    return re.sub(r"<\d+>$", "", t) in _PRIMITIVES


def getter(path: Path) -> Callable[[Any], Any]:
    """A function reading ``path`` out of a message (raises AttributeError/IndexError when the
    message lacks it)."""

    def get(msg: Any) -> Any:
        v = msg
        for attr, indices in path:
            v = getattr(v, attr)
            for i in indices:
                v = v[i]
        return v

    return get


def _set(obj: Any, path: Path, value: Any) -> None:
    *head, (attr, indices) = path
    for a, idx in head:
        obj = getattr(obj, a)
        for i in idx:
            obj = obj[i]
    if indices:
        seq = getattr(obj, attr)
        for i in indices[:-1]:
            seq = seq[i]
        seq[indices[-1]] = value
    else:
        setattr(obj, attr, value)


_INT_BITS = {
    "int8": (True, 8),
    "uint8": (False, 8),
    "int16": (True, 16),
    "uint16": (False, 16),
    "int32": (True, 32),
    "uint32": (False, 32),
    "int64": (True, 64),
    "uint64": (False, 64),
    "byte": (False, 8),
    "octet": (False, 8),
    "char": (False, 8),
}


def _misfit(t: str, value: Any) -> str:
    """Why ``value`` cannot go into a field of rosidl type ``t`` ('' if it fits)."""
    base = re.sub(r"<\d+>$", "", t)
    m, a = _SEQ.match(t), _ARRAY.match(t)
    if m or a:
        if not isinstance(value, list):
            return f"the field is a {t}: expected a list"
        return next((w for w in (_misfit((m or a).group(1), v) for v in value) if w), "")
    if base == "boolean":
        return "" if isinstance(value, bool) else "the field is a boolean: expected true or false"
    if base in ("float", "double"):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        return "" if ok else f"the field is a {base}: expected a number"
    if base in _INT_BITS:
        if isinstance(value, bool) or not isinstance(value, int):
            return f"the field is an {base}: expected an integer"
        signed, bits = _INT_BITS[base]
        lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
        return (
            "" if lo <= value <= hi else f"the field is an {base}: {value} is outside [{lo}, {hi}]"
        )
    if base in ("string", "wstring"):
        return "" if isinstance(value, str) else f"the field is a {base}: expected text"
    return (
        f"the field is a {t}: set its fields one by one (e.g. {base.split('/')[-1].lower()}.x: 1)"
    )


def build_request(cls: Any, constants: dict[str, Any], type_name: str, where: str) -> Any:
    """An instance of ``cls`` with the constant fields set (types checked by rclpy; RobotFileError
    naming the field)."""
    msg = cls()
    for key, value in constants.items():
        path = parse_field_path(key, f"{where}.{key}")
        leaf = walk_path(cls, path, key, type_name, f"{where}.{key}")
        why = _misfit(leaf, value)
        if why:
            raise RobotFileError(
                f"{where}.{key}: cannot set {key} of {type_name} to {value!r}: {why}"
            )
        try:
            _set(msg, path, value)
        except (AssertionError, TypeError, ValueError, IndexError) as e:
            detail = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise RobotFileError(
                f"{where}.{key}: cannot set {key} of {type_name} to {value!r}: {detail}"
            ) from None
    return msg


@dataclass
class ResolvedCall:
    """A call with its imported type, its ready request (or goal) and its success reader."""

    spec: CallSpec
    cls: Any
    request: Any
    success: Callable[[Any], Any] | None


@dataclass
class ResolvedRobot:
    """A robot file checked against the installed interfaces."""

    spec: RobotSpec
    topic_types: dict[str, Any]
    getters: list[Callable[[Any], Any]]
    calls: list[ResolvedCall]  #: per action
    reset: ResolvedCall | None


def _resolve_call(call: CallSpec, where: str) -> ResolvedCall:
    cls = import_type(call.type, f"{where}.type")
    if call.kind == "service":
        req_cls, res_cls, req_key = cls.Request, cls.Response, "request"
    else:
        req_cls, res_cls, req_key = cls.Goal, cls.Result, "goal"
    request = build_request(req_cls, dict(call.request), call.type, f"{where}.{req_key}")
    success = None
    if call.success_path:
        what = "response" if call.kind == "service" else "result"
        walk_path(
            res_cls,
            call.success_path,
            call.success_field,
            f"{call.type} {what}",
            f"{where}.success_field",
        )
        success = getter(call.success_path)
    return ResolvedCall(call, cls, request, success)


def resolve(spec: RobotSpec) -> ResolvedRobot:
    """Import every type of ``spec``, check its field paths and constants (RobotFileError naming
    file, entry, field)."""
    src = spec.source
    topic_types: dict[str, Any] = {}
    topic_first: dict[str, str] = {}
    getters = []
    for f in spec.features:
        where = f"{src}: feature {f.name!r}"
        cls = import_type(f.type, f"{where}.type")
        if f.topic in topic_types and topic_first[f.topic] != f.type:
            raise RobotFileError(
                f"{where}.type: topic {f.topic} is read as {topic_first[f.topic]} by another "
                "feature; one topic has one type"
            )
        topic_types[f.topic], topic_first[f.topic] = cls, f.type
        leaf = walk_path(cls, f.field, f.field_text, f.type, f"{where}.field")
        if not _is_primitive(leaf):
            raise RobotFileError(
                f"{where}.field: {f.field_text!r} is a {leaf}; a feature reads one value "
                f"(index a sequence, e.g. {f.field_text}[0], or name a field of the message)"
            )
        if f.predicate.op in (">", ">=", "<", "<=", "between") and leaf in (
            "string",
            "wstring",
            "boolean",
        ):
            raise RobotFileError(
                f"{where}.predicate: {f.predicate} compares numbers but {f.field_text!r} is a "
                f"{leaf}"
            )
        getters.append(getter(f.field))
    calls = [_resolve_call(a.call, f"{src}: action {a.name!r}") for a in spec.actions]
    reset = _resolve_call(spec.reset.call, f"{src}: reset") if spec.reset.call is not None else None
    return ResolvedRobot(spec, topic_types, getters, calls, reset)


__all__ = [
    "ResolvedCall",
    "ResolvedRobot",
    "build_request",
    "getter",
    "import_type",
    "resolve",
    "walk_path",
]
