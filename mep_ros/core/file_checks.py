"""Checks shared by the hand-made YAML files (world files, robot files): reading, YAML errors,
names, named lists.

Each check takes the error class of its file kind (``WorldFileError``, ``RobotFileError``), so a
message always names the file, the entry and the field, in one wording for both kinds.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from itertools import islice
from pathlib import Path
from typing import Any, Callable, TypeVar

import yaml

from .errors import MepError, clip

T = TypeVar("T")

#: a feature, action or world name: letters, digits and '_', not starting with a digit
NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def read_text(path: Path, limit: int, kind: str, err: type[MepError]) -> str:
    """The UTF-8 text of ``path`` (at most ``limit`` bytes); ``err`` says what is wrong
    otherwise."""
    try:
        size = path.stat().st_size
        if size > limit:
            raise err(f"{path}: file is {size} bytes, more than the {limit} a {kind} file may have")
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise err(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise err(f"{path}: cannot read: {e.strerror}") from None


def invalid_yaml(e: Exception, source: str, err: type[MepError]) -> MepError:
    """The error to raise for what a YAML loader raised on ``source`` (with the line and column when
    known)."""
    if isinstance(e, yaml.YAMLError):
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        return err(f"{source}: invalid YAML{at}: {problem}")
    return err(
        f"{source}: invalid YAML: {e}"
    )  # RecursionError, ValueError, TypeError from the loader


def built(build: Callable[[Any, str], T], data: Any, source: str, err: type[MepError]) -> T:
    """``build(data, source)``, every failure as ``err`` naming ``source``: too deep a nesting, or
    another mep error (a condition that does not parse: its message names the entry and the
    field)."""
    try:
        return build(data, source)
    except RecursionError:
        raise err(f"{source}: nesting too deep") from None
    except err:
        raise
    except MepError as e:
        raise err(f"{source}: {e}") from e


def check_header(
    data: Any,
    src: str,
    kind: str,
    err: type[MepError],
    top_keys: set[str],
    required: tuple[str, ...],
    version: int,
) -> tuple[str, str]:
    """The checks a hand-made file starts with: a mapping, only known top-level fields, the required
    ones, the schema ``version``, a valid ``name`` and a string ``description``; returns (name,
    description)."""
    if not isinstance(data, Mapping):
        raise err(f"{src}: a {kind} file must be a YAML mapping, got {type(data).__name__}")
    unknown = set(map(str, data)) - top_keys
    if unknown:
        raise err(
            f"{src}: unknown top-level field(s) {sorted(unknown)}; allowed: {sorted(top_keys)}"
        )
    for key in required:
        if key not in data:
            raise err(f"{src}: missing required field {key!r}")
    got = data.get("version", version)
    if got != version:
        raise err(
            f"{src}: version: unsupported schema version {clip(got)}; this mep_ros reads version "
            f"{version}"
        )
    description = data.get("description") or ""
    if not isinstance(description, str):
        raise err(f"{src}: description: expected a string")
    return check_name(data["name"], f"{src}: name", err), description


def binary_mapping(
    node: Any,
    index: Mapping[str, int],
    where: str,
    err: type[MepError],
    expected: str = "feature: 0|1",
    wrong: str = "features are binary: expected 0 or 1",
) -> list[tuple[str, int]]:
    """``node`` as ``[(feature, 0|1)]``: a non-empty mapping of known features (``index``) to 0 or
    1."""
    if not isinstance(node, Mapping) or not node:
        raise err(f"{where}: expected a non-empty mapping {expected}, got {clip(node)}")
    out = []
    for f, v in node.items():
        if f not in index:
            shown = ", ".join(map(str, islice(index, 12))) + (
                f", ... ({len(index)} in all)" if len(index) > 12 else ""
            )
            raise err(f"{where}.{str(f)[:64]}: unknown feature {clip(f)}; features: {shown}")
        if isinstance(v, bool) or v not in (0, 1):
            raise err(f"{where}.{str(f)[:64]}: {wrong}, got {clip(v)}")
        out.append((str(f), int(v)))
    return out


def goals(
    data: Mapping, index: Mapping[str, int], src: str, err: type[MepError]
) -> tuple[tuple, tuple]:
    """The file's ``goal`` and ``curriculum`` (a list of goals), each as ``((feature, 0|1),
    ...)``."""
    goal = tuple(binary_mapping(data["goal"], index, f"{src}: goal", err))
    curr = data.get("curriculum") or []
    if not isinstance(curr, list):
        raise err(f"{src}: curriculum: expected a list of goals")
    return goal, tuple(
        tuple(binary_mapping(g, index, f"{src}: curriculum[{i}]", err)) for i, g in enumerate(curr)
    )


def check_name(value: Any, where: str, err: type[MepError]) -> str:
    """``value`` if it is a name (see :data:`NAME`)."""
    if not isinstance(value, str) or not NAME.match(value):
        raise err(
            f"{where}: expected a name of letters, digits and '_' not starting with a digit, got "
            f"{clip(value)}"
        )
    return value


def named_entries(
    items: Any, src: str, kind: str, keys: set[str], shape: str, err: type[MepError]
) -> Iterator[tuple[str, str, Mapping[str, Any]]]:
    """The entries of the non-empty list ``src: <kind>s``: ``(name, where, entry)`` for each.

    Every entry must be a mapping (``shape`` says with which fields) with a unique ``name`` and
    no field outside ``keys``; ``where`` is ``"src: <kind> 'name'"`` for the caller's own checks.
    """
    if not isinstance(items, list) or not items:
        raise err(f"{src}: {kind}s: expected a non-empty list of {kind}s")
    seen: set[str] = set()
    for i, entry in enumerate(items):
        where = f"{src}: {kind}s[{i}]"
        if not isinstance(entry, Mapping):
            raise err(f"{where}: expected a mapping with {shape}; got {entry!r}")
        if "name" not in entry:
            raise err(f"{where}: missing required field 'name'")
        name = check_name(entry["name"], f"{where}.name", err)
        where = f"{src}: {kind} {name!r}"
        if name in seen:
            raise err(f"{where}.name: duplicate {kind} name")
        seen.add(name)
        extra = set(map(str, entry)) - keys
        if extra:
            raise err(f"{where}: unknown field(s) {sorted(extra)}; allowed: {sorted(keys)}")
        yield name, where, entry
