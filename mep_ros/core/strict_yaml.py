"""The one strict YAML loader of the hand-made files (world files, robot files): safe, linear, and
it names the line.

It builds on PyYAML's safe loader (libyaml's parser and composer when present) and refuses what a
hand-written file never needs and an attacker would use: aliases (``*a`` of an ``&a``: an alias bomb
expands exponentially), merge keys (``<<``), tagged collections and duplicate keys. Every problem is
raised as the caller's error class (``WorldFileError``, ``RobotFileError``) naming the file, the
line and the column. The cyclic garbage collector is paused while a big document is built (see
:func:`gc_paused`).
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator
from typing import Any

import yaml
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from .errors import MepError
from .file_checks import invalid_yaml


class _Refused(yaml.MarkedYAMLError):
    """Well-formed YAML that a hand-made file may not use (an alias, a merge key, a tagged
    collection, a duplicate key)."""


_MAP, _SEQ, _STR = "tag:yaml.org,2002:map", "tag:yaml.org,2002:seq", "tag:yaml.org,2002:str"
_MERGE = "tag:yaml.org,2002:merge"


class _StrictLoading:
    """Build the document from the composed nodes without recursion, refusing what a hand-made file
    may not use.

    An alias (``*a``) makes the composer hand out the anchored node again, so a node met twice is an
    alias: refused, naming both places. Also refused: duplicate keys (naming both lines), merge keys
    (``<<``) and tagged collections (``!!set``, ``!!omap``, ...). Scalars go through the safe
    constructors (``SafeConstructor``); mappings and lists are built here in one pass, in document
    order.
    """

    kind = "YAML"  # what the messages call the file ("world", "robot")

    def construct_document(self, node: Any) -> Any:
        root = self._container(node)
        if root is None:
            return super().construct_document(node)  # type: ignore[misc]  - a scalar document
        seen = {id(node)}
        stack = [(node, root, iter(node.value), {})]
        while stack:
            parent, out, items, keys = stack[-1]
            item = next(items, None)
            if item is None:
                stack.pop()
                continue
            if isinstance(out, dict):
                key_node, value_node = item
                if key_node.tag == _MERGE:
                    raise _Refused(
                        problem=f"merge key '<<' is not allowed in {self.kind} files",
                        problem_mark=key_node.start_mark,
                    )
                self._once(key_node, seen, key_node.start_mark, "a key")
                key = self._scalar(key_node)
                try:
                    first = keys.get(key)
                except TypeError:
                    raise _Refused(
                        problem="a mapping key must be a scalar", problem_mark=key_node.start_mark
                    ) from None
                if first is not None:
                    raise _Refused(
                        problem=f"duplicate key {key!r} (first at line {first.line + 1}); "
                        "a key may appear only once in a mapping",
                        problem_mark=key_node.start_mark,
                    )
                keys[key] = key_node.start_mark
                self._once(value_node, seen, key_node.start_mark, f"the value of {key!r}")
                value = self._container(value_node)
                out[key] = self._scalar(value_node) if value is None else value
            else:
                value_node = item
                self._once(value_node, seen, parent.start_mark, f"item {len(out)} of the list")
                value = self._container(value_node)
                out.append(self._scalar(value_node) if value is None else value)
            if value is not None:
                stack.append((value_node, value, iter(value_node.value), {}))
        return root

    def _once(self, node: Any, seen: set[int], where: Any, what: str) -> None:
        if id(node) in seen:
            m = node.start_mark
            raise _Refused(
                problem=f"{what} is an alias of the node anchored at line {m.line + 1}, column "
                f"{m.column + 1}; anchors and aliases are not allowed in {self.kind} files",
                problem_mark=where,
            )
        seen.add(id(node))

    def _container(self, node: Any) -> dict | list | None:
        """A new empty dict or list for a mapping or list node, None for a scalar."""
        if isinstance(node, MappingNode) and node.tag == _MAP:
            return {}
        if isinstance(node, SequenceNode) and node.tag == _SEQ:
            return []
        if isinstance(node, (MappingNode, SequenceNode)):
            raise _Refused(
                problem=f"tag {node.tag!r} is not allowed in {self.kind} files",
                problem_mark=node.start_mark,
            )
        return None

    def _scalar(self, node: Any) -> Any:
        if node.tag == _STR and isinstance(node, ScalarNode):
            return node.value
        return self.construct_object(node, deep=True)  # type: ignore[attr-defined]  - safe constructors only


class PyStrictLoader(_StrictLoading, yaml.SafeLoader):
    """The strict safe loader in pure Python."""


if getattr(yaml, "__with_libyaml__", False):

    class StrictLoader(_StrictLoading, yaml.CSafeLoader):  # type: ignore[misc]
        """The strict safe loader on libyaml (parsing and composing in C: about 4x faster than pure
        Python)."""
else:  # pragma: no cover - PyYAML built without libyaml
    StrictLoader = PyStrictLoader  # type: ignore[misc]


def parse_document(text: str, source: str, kind: str, err: type[MepError]) -> Any:
    """The single YAML document of ``text`` (the ``kind`` file ``source``) through
    :class:`StrictLoader`."""
    loader = StrictLoader(text)
    loader.kind = kind
    try:
        return loader.get_single_data()
    except _Refused as e:
        mark = e.problem_mark
        raise err(
            f"{source}: line {mark.line + 1}, column {mark.column + 1}: {e.problem}"
        ) from None
    except (yaml.YAMLError, RecursionError, ValueError, TypeError) as e:
        raise invalid_yaml(e, source, err) from None
    finally:
        loader.dispose()


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector: a big world allocates millions of objects without cycles,
    and the collector's passes over them grew with the heap (100,000 features: 3x the time, and not
    linear)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


__all__ = ["PyStrictLoader", "StrictLoader", "gc_paused", "parse_document"]
