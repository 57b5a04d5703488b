"""The ros2msg schema texts the recorder writes: every mep type (and the service event and action
types) decodes rclpy's CDR with rosbags from the text alone, field for field, and hashes as rosidl
does."""

from __future__ import annotations

import json
import math
import re

import pytest

from mep_ros.bag import types as T
from mep_ros.bag.typestore import jazzy, register_schema

rclpy = pytest.importorskip("rclpy")

MSGS = sorted(p.stem for p in (T._share("mep_msgs") / "msg").glob("*.msg"))
SRVS = sorted(p.stem for p in (T._share("mep_msgs") / "srv").glob("*.srv"))
ACTIONS = sorted(p.stem for p in (T._share("mep_msgs") / "action").glob("*.action"))
TYPES = (
    [f"mep_msgs/msg/{m}" for m in MSGS]
    + [f"mep_msgs/srv/{s}_Event" for s in SRVS]
    + [f"mep_msgs/action/{a}_{p}" for a in ACTIONS for p in ("FeedbackMessage", "Goal", "Result")]
    + ["action_msgs/msg/GoalStatusArray", "std_srvs/srv/Trigger_Event", "std_msgs/msg/Float32"]
)


def sample(slot, k: int):
    """A value of rosidl type ``slot`` that is not the default (so a decoder mix-up shows)."""
    from rosidl_parser import definition as d

    if isinstance(slot, d.NamespacedType):
        return populate(T.message_class("/".join([*slot.namespaces, slot.name]))(), k + 1)
    if isinstance(slot, (d.UnboundedString, d.BoundedString, d.UnboundedWString, d.BoundedWString)):
        return f"v{k}"
    if isinstance(slot, d.Array):
        return [sample(slot.value_type, k + i) for i in range(slot.size)]
    if isinstance(slot, (d.UnboundedSequence, d.BoundedSequence)):
        n = min(2, getattr(slot, "maximum_size", 2))
        return [sample(slot.value_type, k + i) for i in range(n)]
    name = slot.typename
    if name == "boolean":
        return k % 2 == 0
    if name in ("float", "double"):
        return 1.5 + k
    if name == "char":
        return k % 100 + 1
    if name == "octet":
        return bytes([k % 200 + 1])
    return k % 100 + 1


def populate(msg, k: int = 1):
    for i, (name, slot) in enumerate(zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES)):
        setattr(msg, name, sample(slot, k + i))
    return msg


def plain(v):
    """A comparable value of an rclpy message or a rosbags-decoded one."""
    if hasattr(v, "get_fields_and_field_types"):
        return {n: plain(getattr(v, n)) for n in v.get_fields_and_field_types()}
    if hasattr(v, "__dataclass_fields__"):
        skip = (
            "__msgtype__",
            "structure_needs_at_least_one_member",
        )  # the byte rosidl gives an empty message
        return {
            n: plain(getattr(v, n))
            for n in v.__dataclass_fields__
            if n not in skip and not n.isupper()
        }
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if hasattr(v, "tolist"):
        return plain(v.tolist())
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, float):
        return round(v, 5)
    return v


def installed_hash(msgtype: str) -> str | None:
    pkg, ns, name = T.split_type(msgtype)
    base = re.sub(r"_(Event|Request|Response|FeedbackMessage|Goal|Result|Feedback)$", "", name)
    path = T._share(pkg) / ns / f"{base if ns != 'msg' else name}.json"
    for h in json.loads(path.read_text())["type_hashes"]:
        if h["type_name"] == msgtype:
            return h["hash_string"]
    return None


@pytest.mark.parametrize("msgtype", TYPES)
def test_schema_decodes_rclpy_cdr_field_for_field(msgtype):
    from rclpy.serialization import serialize_message

    from mep_ros.bag.types import message_class as get_message

    text = T.msgdef(msgtype)
    chunks = text.split("\n" + T.SEP + "\n")
    assert chunks[0].rstrip("\n") == T.own_definition(msgtype).rstrip("\n")
    heads = [c.split("\n", 1)[0] for c in chunks[1:]]
    assert all(re.fullmatch(r"MSG: [a-z_]+/(msg|srv|action)/[A-Za-z0-9_]+", h) for h in heads), (
        heads
    )
    assert len(set(heads)) == len(heads)
    msg = populate(get_message(msgtype)())
    ts = jazzy()
    register_schema(ts, text, msgtype)
    back = ts.deserialize_cdr(serialize_message(msg), msgtype)
    assert plain(back) == plain(msg)
    assert not any(isinstance(x, float) and math.isnan(x) for x in plain(msg).values())


@pytest.mark.parametrize("msgtype", [t for t in TYPES if "/srv/" not in t])
def test_schema_hash_matches_rosidl(msgtype):
    """rosbags checks a stored type hash against the schema: for msg and action types ours agree
    with rosidl's."""
    want = installed_hash(msgtype)
    assert want and T.type_hash(msgtype) == want


@pytest.mark.parametrize("msgtype", [t for t in TYPES if t.split("/")[1] == "msg"])
def test_schema_parses_in_mcap_ros2(msgtype):
    from mcap_ros2._dynamic import generate_dynamic
    from rclpy.serialization import serialize_message

    from mep_ros.bag.types import message_class as get_message

    msg = populate(get_message(msgtype)())
    decoders = generate_dynamic(msgtype, T.msgdef(msgtype))
    back = decoders[msgtype](serialize_message(msg))
    assert plain_mcap(back) == plain(msg)


def plain_mcap(v):
    if hasattr(v, "__slots__") and hasattr(v, "_type"):
        return {n: plain_mcap(getattr(v, n)) for n in v.__slots__}
    if isinstance(v, (list, tuple)):
        return [plain_mcap(x) for x in v]
    return plain(v)


@pytest.mark.parametrize(
    "msgtype",
    [
        "mep_msgs/msg/LibrarySnapshot",
        "mep_msgs/srv/Act_Event",
        "mep_msgs/action/ExecuteSkill_FeedbackMessage",
        "action_msgs/msg/GoalStatusArray",
    ],
)
def test_types_installed_without_interface_files_get_their_schema_from_the_class(
    msgtype, monkeypatch
):
    from rclpy.serialization import serialize_message

    def missing(package: str, ns: str, base: str) -> str:
        raise T.BagError(f"no interface file for {package}/{ns}/{base}")

    monkeypatch.setattr(T, "_file", missing)
    text = T.msgdef.__wrapped__(msgtype)  # not the cached text of the files
    assert "#" not in text and "\nMSG: " in text  # no comments: the text came from the class
    msg = populate(T.message_class(msgtype)())
    ts = jazzy()
    register_schema(ts, text, msgtype)
    assert plain(ts.deserialize_cdr(serialize_message(msg), msgtype)) == plain(msg)


def test_unknown_type_is_named():
    with pytest.raises(T.BagError, match="not installed|no interface file"):
        T.msgdef("no_such_pkg/msg/Nothing")
