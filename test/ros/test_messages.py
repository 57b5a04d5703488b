"""mep_msgs_py: round trip per type, validation naming the bad field, String conversion, names."""

from __future__ import annotations

import dataclasses
import json

import pytest

from mep_msgs_py import messages, names
from mep_msgs_py.messages import (Feedback, GoalResult, LibrarySnapshot, Proposal, Reply, SkillEvent, SkillList,
                                  SkillResult, State, TrainReport, Transition, WorldDescription, decode, encode)
from mep_ros.core.errors import MepError, MessageError

SAMPLES = [
    State(world="mining", state=5, true_features=("wood", "string"), episode=2, step=3, seq=9, session="abc"),
    Transition(seq=7, world="mining", action="get_wood", action_index=0, before=0, after=1, episode=1, step=1,
               session="abc", stamp=12.5),
    WorldDescription(name="w", features=("a", "b"), actions=("x",), effects=[[[0, 1]]], episode_length=10,
                     goal={"a": 1}, curriculum=[{"a": 1}], state=0, session="s"),
    SkillResult(skill="a_to_1", success=True, steps=3, start_state=0, end_state=1, arm=("x", "skill:b_to_1"),
                message="effect reached", seconds=0.1),
    GoalResult(goal={"a": 1}, success=False, steps=40, skills=("a_to_1",), attempts=3, message="budget"),
    SkillEvent(event="arm_created", skill="a_to_1", arm=("x",), data={"n": 1}, stamp=1.0),
    LibrarySnapshot(world="w", skills=[{"skill": "a_to_1"}], totals={"arms": 1}, observations=4),
    Feedback(source="skill_server", kind="train", done=100, total=5000),
    SkillList(skills=("a_to_1", "b_to_0"), busy=True, world="w"),
    Proposal(skill="a_to_1", state=0, data={"chosen": ["x"]}),
    TrainReport(steps=10, seconds=0.5, skills=("a_to_1",), arms=2),
    Reply(ok=False, message="busy", data={"code": "busy"}),
]


def test_every_type_has_a_sample():
    assert {type(m).TYPE for m in SAMPLES} == set(messages.REGISTRY)


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: m.TYPE)
def test_round_trip(msg):
    text = encode(msg)
    d = json.loads(text)
    assert d["type"] == msg.TYPE and d["version"] == messages.SCHEMA_VERSION
    back = decode(text)
    assert back == msg and type(back) is type(msg)
    assert decode(text, type(msg)) == msg


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: m.TYPE)
def test_bad_field_is_named(msg):
    d = msg.to_dict()
    f = dataclasses.fields(msg)[0].name
    d[f] = [1] if isinstance(d[f], dict) else {"not": "right"}
    with pytest.raises(MessageError, match=rf"{msg.TYPE}\.{f}"):
        decode(json.dumps(d))


def test_validation_errors():
    t = SAMPLES[1].to_dict()
    for mutate, pattern in [
        (lambda d: d.pop("seq"), r"Transition\.seq: required field missing"),
        (lambda d: d.update(before=True), r"Transition\.before: expected an integer"),
        (lambda d: d.update(stamp=float("nan")), r"invalid JSON|finite"),
        (lambda d: d.update(extra=1), r"Transition\.extra: unknown field"),
        (lambda d: d.update(version=99), r"Transition\.version: schema version 99"),
        (lambda d: d.update(type="Nope"), r"unknown message type"),
    ]:
        d = dict(t)
        mutate(d)
        with pytest.raises(MessageError, match=pattern):
            decode(json.dumps(d))
    with pytest.raises(MessageError, match="expected State, got Transition"):
        decode(encode(SAMPLES[1]), State)
    for bad in ("", "{", "[]", "null", b"\xff\xfe", "1" * 10):
        with pytest.raises(MepError):
            decode(bad)


def test_encode_validates():
    with pytest.raises(MessageError, match=r"State\.state"):
        encode(State(world="w", state="zero"))  # type: ignore[arg-type]


def test_codec_imports_no_ros():
    import subprocess
    import sys
    code = ("import sys, mep_msgs_py, mep_msgs_py.messages, mep_msgs_py.names; "
            "bad=[m for m in sys.modules if m.split('.')[0] in ('rclpy','std_msgs','std_srvs')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_string_conversion():
    from mep_msgs_py.ros import from_string_msg, to_string_msg
    m = to_string_msg(SAMPLES[0])
    assert type(m).__name__ == "String"
    assert from_string_msg(m, State) == SAMPLES[0]


@pytest.mark.parametrize("raw,want", [("pick-up", "pick_up"), ("2step", "n_2step"), ("a  b", "a_b"),
                                      ("__x__", "x"), ("", "unnamed"), ("é/ü", "unnamed"), ("ok_1", "ok_1")])
def test_sanitize_gives_valid_ros_tokens(raw, want):
    from rclpy.validate_topic_name import validate_topic_name
    tok = names.sanitize_token(raw)
    assert tok == want
    validate_topic_name(f"skills/{tok}/execute")  # raises on an invalid name
    validate_topic_name(names.world_act(raw))


def test_skill_names_and_builders():
    assert names.skill_name("necklace", 1) == "necklace_to_1"
    assert names.skill_execute("necklace_to_1") == "skills/necklace_to_1/execute"
    assert names.skill_propose("a-b") == "skills/a_b/propose"
    assert names.service_event("world/reset") == "world/reset/_service_event"
    for n in (names.WORLD_STATE, names.WORLD_TRANSITIONS, names.SKILL_SERVER_LIBRARY, names.GOAL_EXECUTOR_RUN):
        assert not n.startswith("/")
