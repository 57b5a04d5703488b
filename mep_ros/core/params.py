"""The one declarative validator of settings: a :class:`Spec` per setting (type, default, range or
choices, doc).

Every setting of the package is declared once as a :class:`Spec` built by :func:`integer`,
:func:`number`, :func:`flag`, :func:`choice` or :func:`text`, and checked by it:

- a class decorated with :func:`checked_dataclass` declares its fields as specs and becomes a frozen
  dataclass that validates every field on construction (``MepConfig``, the baselines' configs,
  the deep world generator's options);
- a function or a mutable object checks its values with :func:`check_all` against a mapping of
  specs (the random world generator, the stacks' ``tree_xml``/``solve``, ``ExperimentSpec``);
- a ROS node declares ``mep_ros.ros.process.params.Param(name, spec)``, whose descriptor carries the
  spec's range and doc and whose values the spec checks.

A refused value always reads ``<Owner>.<name>: got <value>; allowed: <what> (default <default>)``.
:func:`describe` lists a dataclass's (or a mapping's) settings for documentation and for
declaring node parameters. Numbers must be finite; a bound may be open (``delta < 1``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError, clip

#: The kinds of setting a :class:`Spec` declares.
KINDS = ("int", "float", "bool", "choice", "str")
#: Metadata key of a dataclass field that carries its :class:`Spec`.
SPEC_KEY = "mep_spec"


@dataclass(frozen=True)
class Spec:
    """One setting: its kind, default, allowed values and what it is for (build it with
    :func:`integer` & co)."""

    kind: str
    default: Any  #: None: no default (an argument that is always given)
    doc: str
    min: float | None = None  #: lower bound (None: unbounded)
    max: float | None = None  #: upper bound (None: unbounded)
    min_open: bool = False  #: the lower bound itself is refused
    max_open: bool = False  #: the upper bound itself is refused
    choices: tuple[Any, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Spec: unknown kind {self.kind!r}")
        if self.default is not None and not self.accepts(self.default):
            raise ValueError(f"Spec: default {self.default!r} is outside {self.allowed()}")

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` is allowed."""
        kind = self.kind
        if kind == "bool":
            return isinstance(value, bool)
        if kind == "choice":
            return any(type(value) is type(c) and value == c for c in self.choices)
        if kind == "str":
            return isinstance(value, str)
        if isinstance(value, bool) or not isinstance(
            value, (int, float) if kind == "float" else int
        ):
            return False
        if isinstance(value, float) and not math.isfinite(value):
            return False
        lo, hi = self.min, self.max
        return not (
            (lo is not None and (value < lo or (self.min_open and value == lo)))
            or (hi is not None and (value > hi or (self.max_open and value == hi)))
        )

    def allowed(self) -> str:
        """What is allowed, in words (``an integer >= 1``, ``a number in [0.0, 1.0)``, ``one of 'a',
        'b'``)."""
        if self.kind == "bool":
            return "true or false"
        if self.kind == "choice":
            return "one of " + ", ".join(map(repr, self.choices))
        if self.kind == "str":
            return "a string"
        lo, hi = self.min, self.max
        if self.kind == "int":
            if lo is not None and hi is not None:
                return f"an integer in [{lo}, {hi}]"
            return (
                f"an integer >= {lo}"
                if lo is not None
                else f"an integer <= {hi}"
                if hi is not None
                else "an integer"
            )
        left = "(-inf" if lo is None else f"{'(' if self.min_open else '['}{lo}"
        right = "inf)" if hi is None else f"{hi}{')' if self.max_open else ']'}"
        return f"a number in {left}, {right}"

    def check(self, value: Any, where: str) -> Any:
        """``value`` if allowed (an integer widened to float for a number), else
        :class:`ConfigError`.

        ``where`` names the setting as ``<Owner>.<name>``; the error reads
        ``<where>: got <value>; allowed: <what> (default <default>)``.
        """
        if not self.accepts(value):
            raise ConfigError(self.refusal(where, value))
        return float(value) if self.kind == "float" else value

    def refusal(self, where: str, value: Any) -> str:
        """The one error text of a refused ``value``."""
        default = "" if self.default is None else f" (default {self.default!r})"
        return f"{where}: got {clip(value)}; allowed: {self.allowed()}{default}"

    def coerce(self, value: Any) -> Any:
        """``value`` as this kind where that loses nothing (2.0 for an integer, 2 for a number),
        else unchanged.

        For values that come through a format without the distinction (JSON, ROS parameters).
        """
        if self.kind == "int" and isinstance(value, float) and value.is_integer():
            return int(value)
        if self.kind == "float" and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        return value

    def with_default(self, default: Any) -> Spec:
        """The same setting with another default (checked)."""
        return dataclasses.replace(self, default=default)

    def row(self, name: str) -> dict[str, Any]:
        """The setting as one :func:`describe` row."""
        return {
            "name": name,
            "kind": self.kind,
            "default": self.default,
            "allowed": self.allowed(),
            "doc": self.doc,
            "min": self.min,
            "max": self.max,
            "choices": tuple(self.choices),
        }


def integer(
    default: int | None, doc: str, *, min: int | None = None, max: int | None = None
) -> Spec:
    """An integer setting in ``[min, max]`` (a bool is refused)."""
    return Spec("int", default, doc, min, max)


def number(
    default: float | None,
    doc: str,
    *,
    min: float | None = None,
    max: float | None = None,
    min_open: bool = False,
    max_open: bool = False,
) -> Spec:
    """A finite number (an int is accepted) in ``[min, max]``, a bound excluded when ``*_open``."""
    return Spec(
        "float",
        default,
        doc,
        None if min is None else float(min),
        None if max is None else float(max),
        min_open,
        max_open,
    )


def flag(default: bool, doc: str) -> Spec:
    """A true/false setting."""
    return Spec("bool", default, doc)


def choice(default: Any, choices: tuple[Any, ...], doc: str) -> Spec:
    """One of ``choices`` (of the same type)."""
    return Spec("choice", default, doc, choices=tuple(choices))


def text(default: str, doc: str) -> Spec:
    """Any string (what it means is checked where it is used: a path, a list of names)."""
    return Spec("str", default, doc)


def checked_dataclass(cls: type) -> type:
    """Make ``cls`` a frozen dataclass whose class attributes that are :class:`Spec` are its
    validated fields.

    Construction (and ``dataclasses.replace``) checks every field with :func:`validate`, then runs
    the class's own ``__post_init__`` if it has one (for rules across fields).
    """
    for name, value in list(vars(cls).items()):
        if isinstance(value, Spec):
            setattr(cls, name, dataclasses.field(default=value.default, metadata={SPEC_KEY: value}))
    own = vars(cls).get("__post_init__")

    def __post_init__(self: Any) -> None:
        validate(self)
        if own is not None:
            own(self)

    cls.__post_init__ = __post_init__  # type: ignore[attr-defined]
    return dataclass(frozen=True)(cls)


def specs(owner: type | Mapping[str, Spec]) -> dict[str, Spec]:
    """The specs of a :func:`checked_dataclass` class's fields, or the mapping itself."""
    if isinstance(owner, Mapping):
        return dict(owner)
    return {
        f.name: f.metadata[SPEC_KEY] for f in dataclasses.fields(owner) if SPEC_KEY in f.metadata
    }


def check_all(owner: str, declared: Mapping[str, Spec], values: Mapping[str, Any]) -> None:
    """Check each of ``values`` against its spec in ``declared``; the first refused raises
    :class:`ConfigError`."""
    for name, value in values.items():
        declared[name].check(value, f"{owner}.{name}")


def validate(obj: Any) -> None:
    """Check every field of the :func:`checked_dataclass` instance ``obj`` (owner: its class
    name)."""
    declared = specs(type(obj))
    check_all(type(obj).__name__, declared, {n: getattr(obj, n) for n in declared})


def describe(owner: type | Mapping[str, Spec]) -> list[dict[str, Any]]:
    """Every setting of a :func:`checked_dataclass` class (or mapping of specs) as a row: name,
    kind, default, allowed, doc, min, max, choices (``min``/``max`` None: unbounded; an open bound
    is only in ``allowed``)."""
    return [s.row(name) for name, s in specs(owner).items()]


def from_mapping(cls: type, d: Any) -> Any:
    """``cls(**d)`` for a :func:`checked_dataclass` class: unknown keys refused by name, numbers
    coerced (:meth:`Spec.coerce`)."""
    if not isinstance(d, Mapping):
        raise ConfigError(f"{cls.__name__}: expected a mapping, got {type(d).__name__}")
    declared = specs(cls)
    unknown = sorted(set(d) - set(declared), key=str)
    if unknown:
        raise ConfigError(
            f"{cls.__name__}: unknown field(s) {', '.join(map(str, unknown))}; "
            f"known: {', '.join(sorted(declared))}"
        )
    return cls(**{k: declared[k].coerce(v) for k, v in d.items()})
