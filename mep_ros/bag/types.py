"""The installed interface types as a bag needs them: the mep topics' types, full ``ros2msg``
schema texts, classes and type hashes.

The MCAP schema of a channel is, as rosbag2 writes it, the type's own definition followed, for
each type it uses (recursively, each once), by a line of 80 ``=``, a line ``MSG: pkg/msg/Type``
and that type's definition. Definitions come from the installed interface files
(``share/<pkg>/msg/*.msg``, ``srv/*.srv``, ``action/*.action`` found through the ament index), so
comments and constants are kept. Types that have no file of their own are composed here the way
rosidl composes them:

* ``pkg/srv/X_Request`` / ``X_Response``: the two halves of ``X.srv``;
* ``pkg/srv/X_Event`` (service introspection): ``service_msgs/ServiceEventInfo info``,
  ``X_Request[<=1] request``, ``X_Response[<=1] response``;
* ``pkg/action/X_Goal`` / ``X_Result`` / ``X_Feedback``: the three parts of ``X.action``;
* ``pkg/action/X_FeedbackMessage`` (topic ``<action>/_action/feedback``): ``goal_id`` and
  ``feedback``;
* ``pkg/action/X_SendGoal_*`` / ``X_GetResult_*`` (the action's services, their events too).

In the parts of ``.srv`` and ``.action`` files a type name without a package is written out as
``pkg/Type``: readers resolve a bare name relative to the *enclosing* type's name, which for
``pkg/srv/X_Response`` would not be ``pkg/msg``. A type installed without its interface files
gets its definition from its generated class (fields only).

Reading the texts back: :mod:`.typestore`. Nothing here imports rclpy.
"""

from __future__ import annotations

import os
import re
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any

from mep_msgs_py import names
from mep_ros.core.errors import BagError
from mep_ros.ros.robot.interfaces import interface_class

from .typestore import jazzy, register_schema

SEP = "=" * 80

#: the channel where the recorder copies a world's own record (its world/history): a bag name, never
#: a topic
WORLD_RECORD = "world/record"

#: mep topics (relative names) and the typed message each carries; the old format had String on all
#: of them
MEP_TOPICS = {
    names.WORLD_STATE: "mep_msgs/msg/State",
    names.WORLD_TRANSITIONS: "mep_msgs/msg/Transition",
    WORLD_RECORD: "mep_msgs/msg/Transition",
    names.WORLD_DESCRIPTION: "mep_msgs/msg/WorldDescription",
    names.SKILL_SERVER_EVENTS: "mep_msgs/msg/SkillEvent",
    names.SKILL_SERVER_LIBRARY: "mep_msgs/msg/LibrarySnapshot",
    names.SKILL_SERVER_FEEDBACK: "mep_msgs/msg/Feedback",
    names.GOAL_EXECUTOR_FEEDBACK: "mep_msgs/msg/Feedback",
    names.GOAL_EXECUTOR_RESULT: "mep_msgs/msg/GoalResult",
}


def suffix_of(topic: str) -> str | None:
    """The mep topic (relative name, e.g. ``world/transitions``) that ``topic`` ends in, or None."""
    for rel in MEP_TOPICS:
        if topic == "/" + rel or topic.endswith("/" + rel):
            return rel
    return None


#: built-in field types of the .msg format
PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)

#: suffixes of the types rosidl derives from a .srv / .action file, longest first
_SRV_PARTS = ("_Request", "_Response", "_Event")
_ACTION_PARTS = (
    "_SendGoal_Request",
    "_SendGoal_Response",
    "_SendGoal_Event",
    "_GetResult_Request",
    "_GetResult_Response",
    "_GetResult_Event",
    "_FeedbackMessage",
    "_Feedback",
    "_Result",
    "_Goal",
)

_FIELD = re.compile(r"^(\s*)([A-Za-z][A-Za-z0-9_/]*)((?:<=\d+)?(?:\[[^\]]*\])?)(\s+[A-Za-z].*)$")
_PART_SEP = re.compile(r"^---\s*$", re.MULTILINE)


def split_type(msgtype: str) -> tuple[str, str, str]:
    """``("pkg", "msg"|"srv"|"action", "Type")`` of ``pkg/msg/Type`` (``pkg/Type`` means
    ``pkg/msg/Type``)."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] not in ("msg", "srv", "action") or not all(parts):
        raise BagError(f"unsupported message type name {msgtype!r}")
    return parts[0], parts[1], parts[2]


def full_name(ref: str, package: str) -> str:
    """The ``pkg/ns/Type`` a field type names inside ``package`` (a bare name is
    ``package/msg/Type``)."""
    if "/" not in ref:
        return f"{package}/msg/{ref}"
    pkg, ns, name = split_type(ref)
    return f"{pkg}/{ns}/{name}"


def _prefixes() -> list[Path]:
    """Install prefixes to look in: AMENT_PREFIX_PATH, then this interpreter's (the venv holds the
    wheels)."""
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for p in (sys.prefix, sys.base_prefix):
        if Path(p) not in out:
            out.append(Path(p))
    return out


@lru_cache(maxsize=None)
def _share(package: str) -> Path:
    """``share/<package>`` of an installed interface package (ament index first, then the
    prefixes)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(package))
    except Exception:  # no AMENT_PREFIX_PATH (a plain venv) or not indexed: search the prefixes
        pass
    for prefix in _prefixes():
        if (prefix / "share" / package).is_dir():
            return prefix / "share" / package
    raise BagError(
        f"interface package {package!r} is not installed (looked in the ament index and "
        f"{', '.join(str(p) for p in _prefixes())})"
    )


@lru_cache(maxsize=None)
def _file(package: str, ns: str, base: str) -> str:
    path = _share(package) / ns / f"{base}.{ns}"
    try:
        return path.read_text(encoding="utf-8")
    except OSError as e:
        raise BagError(f"no interface file {path} for {package}/{ns}/{base}") from e


def _parts(package: str, ns: str, base: str, n: int) -> list[str]:
    parts = _PART_SEP.split(_file(package, ns, base))
    if len(parts) != n:
        raise BagError(
            f"{package}/{ns}/{base}.{ns}: expected {n} parts separated by ---, found {len(parts)}"
        )
    return [_qualify(p, package) for p in parts]


def _qualify(text: str, package: str) -> str:
    """``text`` with every bare non-primitive field type written ``package/Type``."""
    out = []
    for line in text.splitlines():
        m = _FIELD.match(line)
        if (
            m
            and "/" not in m.group(2)
            and m.group(2) not in PRIMITIVES
            and not line.lstrip().startswith("#")
        ):
            line = f"{m.group(1)}{package}/{m.group(2)}{m.group(3)}{m.group(4)}"
        out.append(line)
    return "\n".join(out).strip("\n") + "\n"


def _event(package: str, ns: str, service: str) -> str:
    return (
        f"service_msgs/ServiceEventInfo info\n{package}/{ns}/{service}_Request[<=1] request\n"
        f"{package}/{ns}/{service}_Response[<=1] response\n"
    )


_BASIC = {
    "boolean": "bool",
    "octet": "byte",
    "float": "float32",
    "double": "float64",
    "long double": "float64",
}


def _slot_text(slot: Any) -> str:
    """The .msg type of a rosidl type (``rosidl_parser.definition``) of a generated message
    class."""
    from rosidl_parser import definition as d

    if isinstance(slot, d.Array):
        return f"{_slot_text(slot.value_type)}[{slot.size}]"
    if isinstance(slot, d.BoundedSequence):
        return f"{_slot_text(slot.value_type)}[<={slot.maximum_size}]"
    if isinstance(slot, d.UnboundedSequence):
        return f"{_slot_text(slot.value_type)}[]"
    if isinstance(
        slot, d.NamespacedType
    ):  # pkg/Type for messages (as .msg files write them), else pkg/srv/Type
        ns = slot.namespaces[1:] if list(slot.namespaces[1:]) != ["msg"] else []
        return "/".join([slot.namespaces[0], *ns, slot.name])
    if isinstance(slot, (d.BoundedString, d.BoundedWString)):
        return (
            "wstring" if isinstance(slot, d.BoundedWString) else "string"
        ) + f"<={slot.maximum_size}"
    if isinstance(slot, d.UnboundedWString):
        return "wstring"
    if isinstance(slot, d.UnboundedString):
        return "string"
    return _BASIC.get(slot.typename, slot.typename)


def definition_from_class(msgtype: str) -> str:
    """The definition of ``msgtype`` from its generated Python class (fields only: no comments or
    constants); for types installed without their interface files."""
    cls = message_class(msgtype)
    fields = cls.get_fields_and_field_types()
    lines = [f"{_slot_text(slot)} {name}" for name, slot in zip(fields, cls.SLOT_TYPES)]
    return "\n".join(lines) + "\n"


def own_definition(msgtype: str) -> str:
    """The definition of ``msgtype`` alone (no dependencies): its installed interface file, else its
    class."""
    try:
        return _own_definition(msgtype)
    except BagError as e:
        try:
            return definition_from_class(msgtype)
        except BagError:
            raise e from None


def _own_definition(msgtype: str) -> str:
    pkg, ns, name = split_type(msgtype)
    if ns == "msg":
        return _file(pkg, "msg", name).strip("\n") + "\n"
    if ns == "srv":
        for suffix in _SRV_PARTS:
            if name.endswith(suffix) and len(name) > len(suffix):
                base = name[: -len(suffix)]
                if suffix == "_Event":
                    return _event(pkg, "srv", base)
                return _parts(pkg, "srv", base, 2)[0 if suffix == "_Request" else 1]
        raise BagError(f"{msgtype}: a service type must end in _Request, _Response or _Event")
    for suffix in _ACTION_PARTS:
        if name.endswith(suffix) and len(name) > len(suffix):
            base = name[: -len(suffix)]
            break
    else:
        raise BagError(f"{msgtype}: an action type must end in one of {', '.join(_ACTION_PARTS)}")
    a = f"{pkg}/action/{base}"
    if suffix in ("_Goal", "_Result", "_Feedback"):
        return _parts(pkg, "action", base, 3)[("_Goal", "_Result", "_Feedback").index(suffix)]
    return {
        "_FeedbackMessage": f"unique_identifier_msgs/UUID goal_id\n{a}_Feedback feedback\n",
        "_SendGoal_Request": f"unique_identifier_msgs/UUID goal_id\n{a}_Goal goal\n",
        "_SendGoal_Response": "bool accepted\nbuiltin_interfaces/Time stamp\n",
        "_GetResult_Request": "unique_identifier_msgs/UUID goal_id\n",
        "_GetResult_Response": f"int8 status\n{a}_Result result\n",
        "_SendGoal_Event": _event(pkg, "action", f"{base}_SendGoal"),
        "_GetResult_Event": _event(pkg, "action", f"{base}_GetResult"),
    }[suffix]


def dependencies(text: str, package: str) -> list[str]:
    """Full names of the non-primitive field types of one definition, in order of first use."""
    out: list[str] = []
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        m = _FIELD.match(line)
        if not m or m.group(2) in PRIMITIVES or "=" in m.group(4):  # constants are primitive anyway
            continue
        name = full_name(m.group(2), package)
        if name not in out:
            out.append(name)
    return out


@lru_cache(maxsize=256)
def msgdef(msgtype: str) -> str:
    """The full ``ros2msg`` schema text of ``msgtype`` (its definition, then every dependency
    once)."""
    pkg, ns, name = split_type(msgtype)
    root = f"{pkg}/{ns}/{name}"
    try:
        top = own_definition(root)
    except BagError:
        text = _from_typestore(root)
        if text is None:
            raise
        return text
    seen = {root}
    chunks = [top.rstrip("\n")]

    def visit(text: str, package: str) -> None:
        for dep in dependencies(text, package):
            if dep in seen:
                continue
            seen.add(dep)
            body = own_definition(dep)
            chunks.extend([SEP, f"MSG: {dep}", body.rstrip("\n")])
            visit(body, dep.split("/", 1)[0])

    visit(top, pkg)
    return "\n".join(chunks) + "\n"


def _from_typestore(msgtype: str) -> str | None:
    """rosbags' own text of a standard type whose interface package is not installed (None if
    unknown)."""
    ts = jazzy()
    if msgtype not in ts.fielddefs:
        return None
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    return text


def message_class(msgtype: str) -> Any:
    """The Python class of an installed ``pkg/msg/T``, ``pkg/srv/T_Event`` (and _Request, _Response)
    or ``pkg/action/T_FeedbackMessage`` (and the other action parts): needed even for raw
    subscriptions."""
    pkg, ns, name = split_type(msgtype)
    try:
        return interface_class(pkg, ns, name)
    except (ImportError, AttributeError) as e:
        raise BagError(f"message type {msgtype!r} is not installed: {e}") from e


def type_hash(msgtype: str, text: str | None = None) -> str:
    """The RIHS01 hash rosbags computes for ``msgtype`` from its schema text ('' when it cannot)."""
    try:
        ts = jazzy()
        register_schema(ts, text or msgdef(msgtype), msgtype)
        return str(ts.hash_rihs01(msgtype))
    except Exception:  # rosbags cannot hash some names (pkg/srv/...): then no hash
        return ""
