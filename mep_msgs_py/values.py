"""Plain Python values to and from the fields of the typed mep_msgs messages, validated, in one
place.

The learner works on states as integer bitsets and on goals as ``{feature: 0|1}``; the wire
carries ``bool[]`` arrays in the world description's feature order, ``FeatureValue`` lists,
``KeyValue`` lists and ``builtin_interfaces/Time`` stamps. The readers here raise
:class:`~mep_msgs_py.errors.MessageError` naming the field and what was wrong; they duck-type their
input, so they read rclpy messages and the messages ``rosbags`` decodes from a bag alike. This
module imports no rclpy.
"""

from __future__ import annotations

import math
import numbers
import time
from typing import Any, Iterable, Mapping, Sequence

from builtin_interfaces.msg import Time

from mep_msgs.msg import FeatureValue, KeyValue, Reply

from .errors import MessageError

#: byte 0 -> "0", byte 1 -> "1" (a bool[] as bytes, turned into the digits of a binary number)
_DIGITS = bytes.maketrans(b"\x00\x01", b"01")

#: Longest text field accepted from a peer (characters): names, sessions, messages.
MAX_TEXT = 256


def bits_to_values(bits: int, n: int) -> list[bool]:
    """The ``bool[]`` of a bitset over ``n`` features (``values[i]`` = bit ``i``)."""
    if bits < 0 or bits >> n:
        raise MessageError(f"state {bits} does not fit {n} features")
    if n == 0:
        return []
    return [c == 49 for c in format(bits, f"0{n}b").encode()[::-1]]


def values_to_bits(values: Sequence[bool] | Any, n: int, where: str = "values") -> int:
    """The bitset of a ``bool[]`` that must have exactly ``n`` entries (raises MessageError naming
    ``where``)."""
    if (
        isinstance(values, (numbers.Number, str)) or values is None
    ):  # bytes(10**12) would allocate 1 TB
        raise MessageError(f"{where}: expected {n} booleans, got {type(values).__name__}")
    try:
        raw = bytes(values)  # list of bools, numpy bool array (rosbags) or bytes
    except (TypeError, ValueError) as e:
        raise MessageError(
            f"{where}: expected {n} booleans, got {type(values).__name__}: {e}"
        ) from e
    if len(raw) != n:
        raise MessageError(f"{where}: expected {n} values (one per feature), got {len(raw)}")
    if n == 0:
        return 0
    if raw.translate(None, b"\x00\x01"):
        raise MessageError(f"{where}: values must be true/false")
    return int(raw[::-1].translate(_DIGITS), 2)


def true_names(bits: int, features: Sequence[str]) -> list[str]:
    """Names of the features that are 1 in ``bits``."""
    return [f for i, f in enumerate(features) if (bits >> i) & 1]


def stamp(seconds: float | None = None) -> Time:
    """A ``builtin_interfaces/Time`` of wall time ``seconds`` (now when None)."""
    t = time.time() if seconds is None else float(seconds)
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=min(int((t - sec) * 1e9), 999_999_999))


def seconds_of(t: Any) -> float:
    """Seconds of a ``builtin_interfaces/Time`` (rclpy or rosbags)."""
    return float(t.sec) + float(t.nanosec) * 1e-9


def feature_values(pairs: Iterable[tuple[str, int]] | Mapping[str, int]) -> list[FeatureValue]:
    """``[FeatureValue]`` of ``{feature: value}`` or ``[(feature, value)]``."""
    items = pairs.items() if isinstance(pairs, Mapping) else pairs
    return [FeatureValue(feature=str(f), value=bool(v)) for f, v in items]


def assignment(
    fvs: Iterable[Any], features: Sequence[str] | None = None, where: str = "goal"
) -> dict[str, int]:
    """``{feature: 0|1}`` of ``FeatureValue`` entries; unknown features (when ``features`` is given)
    and contradicting duplicates are refused, naming the entry."""
    out: dict[str, int] = {}
    known = set(features) if features is not None else None
    for i, fv in enumerate(fvs):
        name, value = str(fv.feature), int(bool(fv.value))
        if known is not None and name not in known:
            raise MessageError(f"{where}[{i}].feature: unknown feature {name[:MAX_TEXT]!r}")
        if out.get(name, value) != value:
            raise MessageError(f"{where}[{i}]: feature {name!r} is asked to be both 0 and 1")
        out[name] = value
    return out


def key_values(data: Mapping[str, Any]) -> list[KeyValue]:
    """``[KeyValue]`` of a flat mapping (values turned into text; floats with 6 significant
    digits)."""
    out = []
    for k, v in data.items():
        if isinstance(v, float):
            text = f"{v:.6g}"
        elif isinstance(v, (list, tuple)):
            text = " ".join(map(str, v))
        else:
            text = str(v)
        out.append(KeyValue(key=str(k), value=text))
    return out


def key_value_dict(kvs: Iterable[Any]) -> dict[str, str]:
    """``{key: value}`` of ``KeyValue`` entries."""
    return {str(kv.key): str(kv.value) for kv in kvs}


def reply(code: int = Reply.OK, message: str = "") -> Reply:
    """A ``mep_msgs/Reply``."""
    return Reply(code=int(code), message=str(message))


#: Reply code -> its constant's name (for people and logs).
CODE_NAMES = {
    getattr(Reply, n): n for n in dir(Reply) if n.isupper() and isinstance(getattr(Reply, n), int)
}


def code_name(code: int) -> str:
    """``BUSY`` for ``Reply.BUSY`` (or the number if unknown)."""
    return CODE_NAMES.get(int(code), str(code))
