"""Field checks of a library document: each refusal is a LibraryError naming the field path, never
long foreign text."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

from ..errors import CLIP, LibraryError, clip

#: Largest count (tries, successes, steps, samples) a library may hold.
MAX_COUNT = 10**12
#: Largest magnitude of a model parameter (finite numbers only).
MAX_PARAM = 1e9


def fail(where: str, what: str) -> LibraryError:
    """The error for field ``where``."""
    return LibraryError(f"library: {where}: {what}")


def type_name(v: Any) -> str:
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a number",
        str: "a string",
        list: "a list",
        dict: "an object",
        type(None): "null",
    }.get(type(v), type(v).__name__)


def obj(
    v: Any, where: str, required: Iterable[str], optional: Iterable[str] = ()
) -> Mapping[str, Any]:
    """``v`` as an object with every ``required`` field and nothing outside ``required`` +
    ``optional``."""
    if not isinstance(v, Mapping):
        raise fail(where, f"expected an object, got {type_name(v)}")
    req = tuple(required)
    for k in req:
        if k not in v:
            raise fail(where, f"missing field {k!r}")
    known = set(req) | set(optional)
    if len(v) > len(known) or any(k not in known for k in v):
        extra = sorted(clip(k, 30) for k in v if k not in known)[:3]
        raise fail(where, f"unknown field(s) {', '.join(extra)}")
    return v


def integer(v: Any, where: str, lo: int, hi: int) -> int:
    """An ``int`` (not a bool) in ``lo .. hi``."""
    if isinstance(v, bool) or not isinstance(v, int):
        raise fail(where, f"expected an integer, got {type_name(v)}")
    if not lo <= v <= hi:
        raise fail(where, f"{clip(v)} is outside {lo}..{hi}")
    return v


def count(v: Any, where: str, hi: int = MAX_COUNT) -> int:
    """A count in ``0 .. hi``."""
    return integer(v, where, 0, hi)


def number(v: Any, where: str, lo: float = -MAX_PARAM, hi: float = MAX_PARAM) -> float:
    """A finite int or float in ``lo .. hi``, as a float."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise fail(where, f"expected a number, got {type_name(v)}")
    if isinstance(v, int) and abs(v) > 2**64:
        raise fail(where, f"{clip(v)} is outside {lo:g}..{hi:g}")
    x = float(v)
    if not math.isfinite(x):
        raise fail(where, f"{clip(v)} is not a finite number")
    if not lo <= x <= hi:
        raise fail(where, f"{clip(v)} is outside {lo:g}..{hi:g}")
    return x


def text(v: Any, where: str, max_len: int = 256) -> str:
    """A string of at most ``max_len`` characters."""
    if not isinstance(v, str):
        raise fail(where, f"expected a string, got {type_name(v)}")
    if len(v) > max_len:
        raise fail(where, f"a string of {len(v)} characters (at most {max_len})")
    return v


def seq(v: Any, where: str, max_len: int, min_len: int = 0) -> list[Any]:
    """A list of ``min_len .. max_len`` items (its length is checked before anything inside it)."""
    if not isinstance(v, list):
        raise fail(where, f"expected a list, got {type_name(v)}")
    if not min_len <= len(v) <= max_len:
        raise fail(where, f"{len(v)} items, allowed {min_len}..{max_len}")
    return v


def ints(
    v: Any, where: str, lo: int, hi: int, min_len: int = 0, max_len: int = MAX_COUNT
) -> list[int]:
    """A list of ``min_len .. max_len`` ints in ``lo .. hi``, checked in bulk and located on
    failure."""
    items = seq(v, where, max_len, min_len)
    if not items or (all(type(x) is int for x in items) and lo <= min(items) and max(items) <= hi):
        return list(items)
    for i, x in enumerate(items):
        integer(x, f"{where}[{i}]", lo, hi)
    raise fail(where, "invalid integers")  # pragma: no cover - the loop above raises


def _state_range(n_features: int) -> str:
    return f"0..{(1 << n_features) - 1} ({n_features} features)"


def state(v: Any, where: str, n_features: int) -> int:
    """A state stored as a decimal string: digits only, within ``0 .. 2**n_features - 1``."""
    hi = (1 << n_features) - 1
    if not isinstance(v, str):
        raise fail(where, f"expected a state as a decimal string, got {type_name(v)}")
    if not v or not (v.isascii() and v.isdigit()):
        raise fail(where, f"{clip(v)} is not a decimal state")
    if len(v) > len(str(hi)) + 2 or int(v) > hi:  # a few leading zeros pass; no huge conversion
        shown = v if len(v) <= CLIP else f"a number of {len(v)} digits"
        raise fail(where, f"{shown} is outside {_state_range(n_features)}")
    return int(v)


def states(v: Any, where: str, n_features: int, max_len: int) -> list[int]:
    """A list of at most ``max_len`` states (see :func:`state`), checked in bulk and located on
    failure."""
    items = seq(v, where, max_len)
    hi = (1 << n_features) - 1
    width = len(str(hi)) + 2
    if all(type(s) is str for s in items):
        if not items:
            return []
        joined = "".join(items)
        if (
            min(map(len, items)) >= 1
            and max(map(len, items)) <= width
            and joined.isascii()
            and joined.isdigit()
        ):
            out = list(map(int, items))
            if max(out) <= hi:
                return out
    for i, s in enumerate(items):  # locate the first bad one for the message
        state(s, f"{where}[{i}]", n_features)
    raise fail(where, "invalid states")  # pragma: no cover - the loop above raises


def flag(v: Any, where: str) -> bool:
    """A JSON boolean."""
    if not isinstance(v, bool):
        raise fail(where, f"expected true or false, got {type_name(v)}")
    return v
