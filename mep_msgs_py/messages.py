"""mep message schemas: frozen dataclasses with a ``type`` and a schema ``version``, and their JSON codec.

Every payload on a mep topic (``std_msgs/msg/String``) or in a mep service response
(``std_srvs/srv/Trigger`` ``message``) is one of these, encoded as a JSON object whose
``type`` names the class and whose ``version`` is the schema version. :func:`decode`
validates every field and raises :class:`~mep_ros.core.errors.MessageError` naming the bad
one. This module imports no ROS (see :mod:`mep_msgs_py.ros` for the ``String`` conversion).

Field types allowed: ``int``, ``float``, ``str``, ``bool``, ``tuple[str, ...]``,
``tuple[int, ...]``, ``dict`` (any JSON object) and ``list`` (any JSON array); an ``| None``
suffix makes a field optional (JSON ``null``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping, TypeVar

from mep_ros.core.errors import MessageError

#: Schema version of every message type in this module.
SCHEMA_VERSION = 1

#: Largest payload :func:`decode` accepts (characters), against memory abuse.
MAX_PAYLOAD = 8 * 1024 * 1024

REGISTRY: dict[str, type["Message"]] = {}

M = TypeVar("M", bound="Message")


def _register(cls: type[M]) -> type[M]:
    REGISTRY[cls.TYPE] = cls
    return cls


@dataclass(frozen=True)
class Message:
    """Base of every mep message: ``TYPE`` (class constant) and ``VERSION`` go into the JSON."""

    TYPE: ClassVar[str] = "Message"
    VERSION: ClassVar[int] = SCHEMA_VERSION

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict with ``type`` and ``version`` first."""
        d: dict[str, Any] = {"type": self.TYPE, "version": self.VERSION}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            d[f.name] = list(v) if isinstance(v, tuple) else v
        return d

    def encode(self) -> str:
        """Compact JSON text of this message."""
        return encode(self)

    @classmethod
    def from_dict(cls: type[M], d: Mapping[str, Any]) -> M:
        """Validate ``d`` (which must carry this class's ``type``) and build the message."""
        return _from_dict(d, cls)


@_register
@dataclass(frozen=True)
class State(Message):
    """The world's current state (topic ``world/state``, latched)."""

    TYPE: ClassVar[str] = "State"
    world: str
    state: int
    #: names of the features that are 1
    true_features: tuple[str, ...] = ()
    episode: int = 0
    step: int = 0
    #: seq of the last transition (0 after a reset)
    seq: int = 0
    session: str = ""


@_register
@dataclass(frozen=True)
class Transition(Message):
    """One primitive step (topic ``world/transitions`` and the reply of ``world/act/<action>``).

    ``seq`` increases by one per step over the life of one world_sim process (``session``),
    so a subscriber can tell its own transitions from others' and drop duplicates.
    """

    TYPE: ClassVar[str] = "Transition"
    seq: int
    world: str
    action: str
    action_index: int
    before: int
    after: int
    episode: int = 0
    step: int = 0
    session: str = ""
    stamp: float = 0.0


@_register
@dataclass(frozen=True)
class WorldDescription(Message):
    """The public part of a world (``world/describe``): never conditions nor noise."""

    TYPE: ClassVar[str] = "WorldDescription"
    name: str
    features: tuple[str, ...]
    actions: tuple[str, ...]
    #: per action, its known unit effects as ``[feature_index, value]`` pairs
    effects: list
    episode_length: int
    #: the world's test goal as ``{feature: value}``
    goal: dict = field(default_factory=dict)
    #: sub-goals, each ``{feature: value}``
    curriculum: list = field(default_factory=list)
    state: int = 0
    session: str = ""


@_register
@dataclass(frozen=True)
class SkillResult(Message):
    """The reply of ``skills/<skill>/execute``."""

    TYPE: ClassVar[str] = "SkillResult"
    skill: str
    success: bool
    steps: int = 0
    start_state: int = 0
    end_state: int = 0
    arm: tuple[str, ...] = ()
    message: str = ""
    cancelled: bool = False
    seconds: float = 0.0


@_register
@dataclass(frozen=True)
class GoalResult(Message):
    """The reply of ``goal_executor/run`` (also published on ``goal_executor/result``)."""

    TYPE: ClassVar[str] = "GoalResult"
    goal: dict
    success: bool
    steps: int = 0
    skills: tuple[str, ...] = ()
    attempts: int = 0
    message: str = ""
    cancelled: bool = False
    seconds: float = 0.0
    start_state: int = 0
    end_state: int = 0
    run: int = 0


@_register
@dataclass(frozen=True)
class SkillEvent(Message):
    """A learner event (topic ``skill_server/events``): arm created/refined/retired/selected, skill executed."""

    TYPE: ClassVar[str] = "SkillEvent"
    event: str
    skill: str = ""
    arm: tuple[str, ...] = ()
    data: dict = field(default_factory=dict)
    stamp: float = 0.0


@_register
@dataclass(frozen=True)
class LibrarySnapshot(Message):
    """Summary of the skill library (topic ``skill_server/library``, latched)."""

    TYPE: ClassVar[str] = "LibrarySnapshot"
    world: str
    skills: list = field(default_factory=list)
    totals: dict = field(default_factory=dict)
    observations: int = 0
    stamp: float = 0.0


@_register
@dataclass(frozen=True)
class Feedback(Message):
    """Progress of a long request (``skill_server/feedback``, ``goal_executor/feedback``)."""

    TYPE: ClassVar[str] = "Feedback"
    source: str
    kind: str
    done: int = 0
    total: int = 0
    message: str = ""
    data: dict = field(default_factory=dict)
    stamp: float = 0.0


@_register
@dataclass(frozen=True)
class SkillList(Message):
    """The reply of ``skill_server/list``."""

    TYPE: ClassVar[str] = "SkillList"
    skills: tuple[str, ...]
    busy: bool = False
    world: str = ""


@_register
@dataclass(frozen=True)
class Proposal(Message):
    """The reply of ``skills/<skill>/propose``: the arm the learner would pick now, with scores."""

    TYPE: ClassVar[str] = "Proposal"
    skill: str
    state: int
    data: dict = field(default_factory=dict)


@_register
@dataclass(frozen=True)
class TrainReport(Message):
    """The reply of ``skill_server/train``."""

    TYPE: ClassVar[str] = "TrainReport"
    steps: int
    seconds: float = 0.0
    skills: tuple[str, ...] = ()
    arms: int = 0
    cancelled: bool = False
    data: dict = field(default_factory=dict)


@_register
@dataclass(frozen=True)
class Reply(Message):
    """A generic answer (reset, save, load, cancel, errors): ``ok`` and a message, optional data."""

    TYPE: ClassVar[str] = "Reply"
    ok: bool
    message: str = ""
    data: dict = field(default_factory=dict)


# ------------------------------------------------------------------------------------- codec
_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    h = _HINTS.get(cls)
    if h is None:
        h = typing.get_type_hints(cls)
        _HINTS[cls] = h
    return h


def _check(value: Any, tp: Any, where: str) -> Any:
    """Validate one field value against its annotation; returns the (normalised) value."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is typing.Union or origin is types.UnionType:
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _check(value, inner[0], where)
    if tp is bool:
        if not isinstance(value, bool):
            raise MessageError(f"{where}: expected true/false, got {type(value).__name__} {value!r:.60}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise MessageError(f"{where}: expected an integer, got {type(value).__name__} {value!r:.60}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise MessageError(f"{where}: expected a finite number, got {type(value).__name__} {value!r:.60}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise MessageError(f"{where}: expected a string, got {type(value).__name__} {value!r:.60}")
        return value
    if tp is dict or origin is dict:
        if not isinstance(value, dict):
            raise MessageError(f"{where}: expected an object, got {type(value).__name__}")
        return value
    if tp is list or origin is list:
        if not isinstance(value, list):
            raise MessageError(f"{where}: expected an array, got {type(value).__name__}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise MessageError(f"{where}: expected an array, got {type(value).__name__}")
        elem = args[0]
        return tuple(_check(v, elem, f"{where}[{i}]") for i, v in enumerate(value))
    raise MessageError(f"{where}: unsupported field type {tp!r}")  # pragma: no cover (schema bug)


def _from_dict(d: Any, expected: type[M] | None = None) -> M:
    if not isinstance(d, dict):
        raise MessageError(f"message: expected a JSON object, got {type(d).__name__}")
    t = d.get("type")
    if not isinstance(t, str):
        raise MessageError("message.type: missing or not a string")
    cls = REGISTRY.get(t)
    if cls is None:
        raise MessageError(f"message.type: unknown message type {t!r:.60}; known: {', '.join(sorted(REGISTRY))}")
    if expected is not None and cls is not expected and expected is not Message:
        raise MessageError(f"message.type: expected {expected.TYPE}, got {t}")
    v = d.get("version")
    if isinstance(v, bool) or not isinstance(v, int):
        raise MessageError(f"{t}.version: missing or not an integer")
    if v != cls.VERSION:
        raise MessageError(f"{t}.version: schema version {v} is not supported (this build reads {cls.VERSION})")
    hints = _hints(cls)
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = [k for k in d if k not in names and k not in ("type", "version")]
    if unknown:
        raise MessageError(f"{t}.{unknown[0]}: unknown field")
    kwargs: dict[str, Any] = {}
    for name, f in names.items():
        if name not in d:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise MessageError(f"{t}.{name}: required field missing")
            continue
        kwargs[name] = _check(d[name], hints[name], f"{t}.{name}")
    return cls(**kwargs)  # type: ignore[return-value]


def encode(msg: Message) -> str:
    """Compact JSON text of ``msg`` (validated on the way: a bad field raises MessageError)."""
    if not isinstance(msg, Message):
        raise MessageError(f"encode: expected a mep message, got {type(msg).__name__}")
    d = msg.to_dict()
    hints = _hints(type(msg))
    for f in dataclasses.fields(msg):
        _check(getattr(msg, f.name), hints[f.name], f"{msg.TYPE}.{f.name}")
    try:
        return json.dumps(d, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as e:
        raise MessageError(f"{msg.TYPE}: not JSON-serialisable: {e}") from e


def decode(text: str | bytes, expected: type[M] | None = None) -> M:
    """Parse and validate JSON ``text``; with ``expected``, the message must be of that class."""
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as e:
            raise MessageError(f"message: not UTF-8: {e}") from e
    if not isinstance(text, str):
        raise MessageError(f"message: expected JSON text, got {type(text).__name__}")
    if len(text) > MAX_PAYLOAD:
        raise MessageError(f"message: payload of {len(text)} characters exceeds {MAX_PAYLOAD}")
    try:
        d = json.loads(text)
    except (ValueError, RecursionError) as e:
        raise MessageError(f"message: invalid JSON: {e}") from e
    return _from_dict(d, expected)


def decode_dict(d: Any, expected: type[M] | None = None) -> M:
    """Validate an already-parsed JSON object."""
    return _from_dict(d, expected)


__all__ = [
    "SCHEMA_VERSION", "REGISTRY", "Message", "State", "Transition", "WorldDescription", "SkillResult",
    "GoalResult", "SkillEvent", "LibrarySnapshot", "Feedback", "SkillList", "Proposal", "TrainReport",
    "Reply", "encode", "decode", "decode_dict",
]
