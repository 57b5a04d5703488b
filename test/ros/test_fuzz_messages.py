"""Fuzzing the typed validation point (mep_ros/ros/world/messages.py, mep_msgs_py.values): any
values, transitions and world descriptions are read into values that fit the world, or refused
with a MessageError that says why."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import bits_to_values, values_to_bits
from mep_ros.ros.world.messages import Step, description_msg, interface_of, read_transition

from ..kit.strategies import MINING, K, N, anything, bool_lists, names


def check_step(step: Step) -> None:
    """A Step is only ever made of values that fit the world."""
    assert 0 <= step.action < K and 0 <= step.before < 2**N and 0 <= step.after < 2**N
    assert isinstance(step.session, str) and len(step.session) <= 64 and 0 <= step.seq < 2**64


def read_or_refuse(msg: Any) -> Step | None:
    try:
        step = read_transition(msg, MINING)
    except MessageError as e:
        assert str(e)
        return None
    check_step(step)
    return step


@settings(max_examples=400, deadline=None)
@given(anything, st.integers(-3, 300))
def test_values_to_bits_any_input(values, n):
    try:
        bits = values_to_bits(values, n)
    except MessageError as e:
        assert str(e)
        return
    assert 0 <= bits < 2 ** max(n, 0) and isinstance(values, (list, tuple, bytes, bytearray))


@settings(max_examples=400, deadline=None)
@given(st.integers(), st.integers(0, 300))
def test_bits_round_trip_any_int(bits, n):
    try:
        values = bits_to_values(bits, n)
    except MessageError:
        assert bits < 0 or bits >> n
        return
    assert len(values) == n and values_to_bits(values, n) == bits


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 2**64 - 1),
    st.text(max_size=80),
    st.text(max_size=20) | st.just(MINING.name),
    names,
    st.integers(0, 2**32 - 1) | st.integers(0, K),
    st.integers(0, 2**32 - 1),
    bool_lists,
    bool_lists,
)
def test_fuzz_typed_transition(seq, session, world, action, index, episode, before, after):
    """Any well-typed Transition (the only kind DDS delivers): a valid Step or MessageError."""
    from mep_msgs.msg import Transition

    msg = Transition(
        seq=seq,
        session=session,
        world=world,
        action=action,
        action_index=index,
        episode=episode,
        before=before,
        after=after,
    )
    step = read_or_refuse(msg)
    if step is not None:
        assert (msg.world, msg.action, len(before), len(after)) == (
            MINING.name,
            MINING.actions[index],
            N,
            N,
        )


@settings(max_examples=400, deadline=None)
@given(
    st.fixed_dictionaries(
        {
            k: anything | st.just(v)
            for k, v in dict(
                seq=1,
                session="s",
                world=MINING.name,
                action=MINING.actions[0],
                action_index=0,
                episode=0,
                before=[False] * N,
                after=[False] * N,
            ).items()
        }
    )
)
@pytest.mark.long
def test_fuzz_duck_typed_transition(fields):
    """Any ints, strings and lists in any field of a duck-typed transition: a valid Step or
    MessageError."""
    read_or_refuse(SimpleNamespace(**fields))


def description_like(features: Any, actions: Any, goal: Any, length: Any, name: Any) -> Any:
    return SimpleNamespace(
        name=name,
        features=features,
        actions=actions,
        episode_length=length,
        goal=SimpleNamespace(values=goal),
        curriculum=[],
    )


fv = st.builds(
    lambda f, v: SimpleNamespace(feature=f, value=v),
    anything | st.sampled_from(MINING.features),
    anything,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.lists(anything | st.sampled_from(MINING.features), max_size=8),
    st.lists(
        st.builds(
            lambda n, e: SimpleNamespace(name=n, effects=e), anything, st.lists(fv, max_size=3)
        ),
        max_size=4,
    ),
    st.lists(fv, max_size=3),
    anything,
    anything,
)
@pytest.mark.long
def test_fuzz_world_description(features, actions, goal, length, name):
    """A peer's WorldDescription: a WorldInterface whose names are unique texts, or MessageError."""
    try:
        iface = interface_of(description_like(features, actions, goal, length, name))
    except MessageError as e:
        assert str(e)
        return
    assert len(set(iface.features)) == len(iface.features) and all(
        isinstance(f, str) for f in iface.features
    )
    assert iface.episode_length >= 0


def test_description_round_trip():
    assert interface_of(description_msg(MINING)) == MINING
