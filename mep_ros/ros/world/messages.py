"""World messages to and from core objects: description, state and transition, validated on the way
in.

Readers here are the validation point for values from outside: a message from a peer is checked
against the world's signature (feature count, action names and indices, text lengths) and a
:class:`~mep_msgs_py.errors.MessageError` names the field that does not fit. The skill server's
messages are :mod:`mep_ros.ros.skill.messages`.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

from mep_msgs.msg import ActionDescription, Assignment, State, Transition, WorldDescription
from mep_msgs_py.errors import MessageError
from mep_msgs_py.values import (
    MAX_TEXT,
    assignment,
    bits_to_values,
    feature_values,
    stamp,
    true_names,
    values_to_bits,
)
from mep_ros.core.port import WorldInterface

#: Most features and actions a described world may have (a bound on what a peer can make us
#: allocate).
MAX_FEATURES = 100_000


def _text(value: Any, where: str, limit: int = MAX_TEXT) -> str:
    if not isinstance(value, str):
        raise MessageError(f"{where}: expected text, got {type(value).__name__}")
    s = value
    if len(s) > limit:
        raise MessageError(f"{where}: {len(s)} characters, at most {limit} allowed")
    return s


def _uint(value: Any, where: str, bits: int) -> int:
    """An unsigned integer field of ``bits`` bits (rclpy and rosbags give ints, numpy ints
    included)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise MessageError(f"{where}: expected an integer, got {type(value).__name__}")
    v = int(value)
    if not 0 <= v < 2**bits:
        raise MessageError(
            f"{where}: {v if abs(v) < 10**30 else 'a huge number'} is not a uint{bits}"
        )
    return v


def description_msg(iface: WorldInterface, state: int = 0, session: str = "") -> WorldDescription:
    """The public description of a world (names and known effects only)."""
    return WorldDescription(
        stamp=stamp(),
        name=iface.name,
        session=session,
        features=list(iface.features),
        actions=[
            ActionDescription(
                name=a, effects=feature_values((iface.features[f], v) for f, v in effs)
            )
            for a, effs in zip(iface.actions, iface.effects)
        ],
        episode_length=int(iface.episode_length),
        goal=Assignment(values=feature_values(iface.goal)),
        curriculum=[Assignment(values=feature_values(g)) for g in iface.curriculum],
        state=bits_to_values(state, iface.n_features),
    )


def interface_of(msg: Any) -> WorldInterface:
    """The learner's :class:`WorldInterface` of a received ``WorldDescription`` (validated)."""
    name = _text(msg.name, "description.name")
    features = [_text(f, f"description.features[{i}]") for i, f in enumerate(msg.features)]
    if len(features) > MAX_FEATURES or len(msg.actions) > MAX_FEATURES:
        raise MessageError(
            f"description: {len(features)} features, {len(msg.actions)} actions; at most "
            f"{MAX_FEATURES} each"
        )
    if len(set(features)) != len(features):
        raise MessageError("description.features: duplicate feature names")
    index = {f: i for i, f in enumerate(features)}
    actions, effects = [], []
    for i, a in enumerate(msg.actions):
        actions.append(_text(a.name, f"description.actions[{i}].name"))
        eff = assignment(a.effects, features, f"description.actions[{i}].effects")
        effects.append(tuple((index[f], v) for f, v in eff.items()))
    if len(set(actions)) != len(actions):
        raise MessageError("description.actions: duplicate action names")
    goal = assignment(msg.goal.values, features, "description.goal")
    curriculum = tuple(
        tuple(assignment(g.values, features, f"description.curriculum[{k}]").items())
        for k, g in enumerate(msg.curriculum)
    )
    length = _uint(msg.episode_length, "description.episode_length", 32)
    return WorldInterface(
        name,
        tuple(features),
        tuple(actions),
        tuple(effects),
        length,
        tuple(goal.items()),
        curriculum,
    )


def state_msg(
    iface: WorldInterface, bits: int, session: str, episode: int, step: int, seq: int
) -> State:
    """A ``State`` message."""
    return State(
        stamp=stamp(),
        world=iface.name,
        session=session,
        episode=int(episode),
        step=int(step),
        seq=int(seq),
        values=bits_to_values(bits, iface.n_features),
        true_features=true_names(bits, iface.features),
    )


def transition_msg(
    iface: WorldInterface,
    session: str,
    seq: int,
    action: int,
    before: int,
    after: int,
    episode: int,
    step: int,
) -> Transition:
    """A ``Transition`` message."""
    n = iface.n_features
    return Transition(
        stamp=stamp(),
        seq=int(seq),
        session=session,
        world=iface.name,
        action=iface.actions[action],
        action_index=int(action),
        episode=int(episode),
        step=int(step),
        before=bits_to_values(before, n),
        after=bits_to_values(after, n),
    )


@dataclass(frozen=True)
class Step:
    """A validated transition: who made it, which action, the states before and after (bitsets)."""

    session: str
    seq: int
    episode: int
    action: int
    before: int
    after: int


def read_state(msg: Any, iface: WorldInterface, where: str = "state") -> int:
    """The bitset of a ``State`` (validated against the world's feature count)."""
    return values_to_bits(msg.values, iface.n_features, f"{where}.values")


def read_transition(msg: Any, iface: WorldInterface) -> Step:
    """A validated :class:`Step` of a ``Transition`` (raises MessageError naming the bad field)."""
    session = _text(msg.session, "transition.session", 64)
    a = _uint(msg.action_index, "transition.action_index", 32)
    if not 0 <= a < iface.n_actions:
        raise MessageError(
            f"transition.action_index: {a} is not an action of world {iface.name!r} "
            f"(0..{iface.n_actions - 1})"
        )
    action, world = _text(msg.action, "transition.action"), _text(msg.world, "transition.world")
    if action != iface.actions[a]:
        raise MessageError(
            f"transition.action: {action!r} is not action {a} ({iface.actions[a]!r}) of world "
            f"{iface.name!r}"
        )
    if world != iface.name:
        raise MessageError(f"transition.world: {world!r}, expected {iface.name!r}")
    n = iface.n_features
    return Step(
        session,
        _uint(msg.seq, "transition.seq", 64),
        _uint(msg.episode, "transition.episode", 32),
        a,
        values_to_bits(msg.before, n, "transition.before"),
        values_to_bits(msg.after, n, "transition.after"),
    )
