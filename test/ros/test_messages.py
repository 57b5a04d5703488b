"""mep_msgs_py and the message modules (world and skill): values to and from typed fields,
validation naming the field, names."""

from __future__ import annotations

import random

import pytest

from mep_msgs.msg import FeatureValue, Reply, Transition
from mep_msgs_py import names
from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import (
    assignment,
    bits_to_values,
    code_name,
    feature_values,
    key_value_dict,
    key_values,
    seconds_of,
    stamp,
    true_names,
    values_to_bits,
)
from mep_ros.core.port import WorldInterface
from mep_ros.core.world_file import load_world
from mep_ros.ros.skill.messages import snapshot_msg
from mep_ros.ros.world.messages import (
    description_msg,
    interface_of,
    read_transition,
    state_msg,
    transition_msg,
)


@pytest.mark.parametrize("n", [0, 1, 7, 22, 64, 1000])
def test_bits_round_trip(n):
    rng = random.Random(n)
    for _ in range(20):
        bits = rng.getrandbits(n) if n else 0
        v = bits_to_values(bits, n)
        assert len(v) == n and all(isinstance(x, bool) for x in v)
        assert values_to_bits(v, n) == bits
        assert all(v[i] == bool((bits >> i) & 1) for i in range(n))


def test_values_are_validated():
    with pytest.raises(MessageError, match="expected 3 values"):
        values_to_bits([True, False], 3, "transition.before")
    with pytest.raises(MessageError, match="does not fit"):
        bits_to_values(8, 3)
    with pytest.raises(MessageError, match="does not fit"):
        bits_to_values(-1, 3)
    with pytest.raises(MessageError, match="true/false"):
        values_to_bits([1, 0, 2], 3)


def test_goal_assignment_names_the_bad_entry():
    fvs = feature_values({"a": 1, "b": 0})
    assert assignment(fvs, ["a", "b"]) == {"a": 1, "b": 0}
    with pytest.raises(MessageError, match=r"goal\[1\].feature: unknown feature 'zz'"):
        assignment(
            [FeatureValue(feature="a", value=True), FeatureValue(feature="zz", value=True)], ["a"]
        )
    with pytest.raises(MessageError, match="both 0 and 1"):
        assignment(
            [FeatureValue(feature="a", value=True), FeatureValue(feature="a", value=False)], ["a"]
        )


def test_stamps_key_values_codes():
    t = stamp(12.25)
    assert (t.sec, t.nanosec) == (12, 250_000_000) and seconds_of(t) == 12.25
    assert key_value_dict(key_values({"p": 0.5, "arm": ["x", "y"], "n": 3})) == {
        "p": "0.5",
        "arm": "x y",
        "n": "3",
    }
    assert code_name(Reply.BUSY) == "BUSY" and code_name(Reply.INTERNAL) == "INTERNAL"


def test_description_round_trip_hides_conditions():
    w = load_world("mining")
    iface = WorldInterface.of(w)
    d = description_msg(iface, state=5, session="s1")
    assert interface_of(d) == iface
    text = str(d)
    for secret in ("condition", "noise", "=="):
        assert secret not in text
    assert values_to_bits(d.state, iface.n_features) == 5


def test_read_transition_validates_against_the_world():
    iface = WorldInterface.of(load_world("mining"))
    t = transition_msg(iface, "sess", 7, 2, 5, 7, 1, 3)
    step = read_transition(t, iface)
    assert (step.session, step.seq, step.action, step.before, step.after) == ("sess", 7, 2, 5, 7)
    bad = []
    for field, value in (
        ("action_index", 99),
        ("action", "make_stick"),
        ("world", "baking"),
        ("before", [True] * 3),
        ("session", "x" * 1000),
    ):
        m = transition_msg(iface, "sess", 7, 2, 5, 7, 1, 3)
        setattr(m, field, value)
        with pytest.raises(MessageError) as e:
            read_transition(m, iface)
        bad.append(str(e.value))
        assert field.split("_")[0] in str(e.value)
    assert len(set(bad)) == 5


def test_state_and_snapshot_messages():
    iface = WorldInterface.of(load_world("mining"))
    s = state_msg(iface, 0b101, "s", 1, 2, 3)
    assert (
        s.true_features == true_names(0b101, iface.features) and len(s.values) == iface.n_features
    )
    snap = {
        "world": "mining",
        "totals": {"skills": 1, "arms": 1, "retired": 0, "steps": 10},
        "skills": [
            {
                "skill": "wood_to_1",
                "feature": "wood",
                "value": 1,
                "attempts": 2,
                "successes": 1,
                "retired": 0,
                "arms": [
                    {
                        "arm": ["get_wood"],
                        "n_s": 1,
                        "n_t": 2,
                        "length": 1,
                        "initial": True,
                        "model": "counts",
                    }
                ],
            }
        ],
        "conditions": [
            {
                "action": "make_stick",
                "form": "all",
                "literals": [["wood", 1]],
                "successes": 9,
                "failures": 3,
                "errors": 0,
            }
        ],
    }
    m = snapshot_msg(snap, observations=4)
    assert m.n_arms == 1 and m.skills[0].arms[0].elements == ["get_wood"] and m.observations == 4
    assert (
        m.conditions[0].form == m.conditions[0].ALL
        and m.conditions[0].literals[0].feature == "wood"
    )


def test_names_are_relative_and_few():
    every = [
        v
        for k, v in vars(names).items()
        if k.isupper()
        and isinstance(v, str)
        and "/" in v
        and k not in ("DEFAULT_NAMESPACE", "SERVICE_EVENT_SUFFIX")
    ]
    assert len(every) > 20 and all(not n.startswith("/") for n in every)
    assert names.service_event(names.WORLD_ACT) == "world/act" + names.SERVICE_EVENT_SUFFIX


def test_transition_type_is_typed():
    assert Transition.get_fields_and_field_types()["before"] == "sequence<boolean>"
