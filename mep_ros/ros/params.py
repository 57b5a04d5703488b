"""Node parameters declared once, each with its default, range and description, validated with a clear error.

A parameter is static (read at start and declared read-only: a later ``set`` is refused by rclpy
with "Trying to set a read-only parameter", so nothing claims success and is then ignored) unless
declared ``dynamic`` (read at every use, bounded by its range).
A wrong value names the parameter, what was given and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from mep_ros.core.errors import ConfigError, clip


@dataclass(frozen=True)
class Param:
    """One parameter: name, default (its type is the parameter's type), description and bounds."""

    name: str
    default: Any
    description: str
    min: float | int | None = None
    max: float | int | None = None
    choices: tuple[str, ...] = ()
    dynamic: bool = False

    def allowed(self) -> str:
        """What values are allowed, in words."""
        kind = type(self.default).__name__
        if self.choices:
            return f"one of {', '.join(map(repr, self.choices))}"
        if self.min is not None or self.max is not None:
            return f"{kind} in [{self.min if self.min is not None else '-inf'}, {self.max if self.max is not None else 'inf'}]"
        return kind

    def check(self, value: Any) -> Any:
        """``value`` if allowed, else :class:`ConfigError` naming the parameter."""
        want = type(self.default)
        ok_type = isinstance(value, want) and not (want is int and isinstance(value, bool))
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok_type = float(value), True
        if not ok_type:
            raise ConfigError(f"parameter {self.name}: got {clip(value)} ({type(value).__name__}), expected {self.allowed()}")
        if self.choices and value not in self.choices:
            raise ConfigError(f"parameter {self.name}: got {clip(value)}, expected {self.allowed()}")
        if (self.min is not None and value < self.min) or (self.max is not None and value > self.max):
            raise ConfigError(f"parameter {self.name}: got {clip(value)}, expected {self.allowed()}")
        return value

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=f"{self.description} (allowed: {self.allowed()}; default {self.default!r})",
                                read_only=not self.dynamic)
        if isinstance(self.default, int) and not isinstance(self.default, bool) and (self.min is not None
                                                                                    or self.max is not None):
            d.integer_range = [IntegerRange(from_value=int(self.min if self.min is not None else -2 ** 63),
                                            to_value=int(self.max if self.max is not None else 2 ** 63 - 1), step=0)]
        elif isinstance(self.default, float) and (self.min is not None or self.max is not None):
            d.floating_point_range = [FloatingPointRange(from_value=float(self.min if self.min is not None else -1e308),
                                                         to_value=float(self.max if self.max is not None else 1e308),
                                                         step=0.0)]
        return d


def declare(node: Node, params: Iterable[Param], renamed: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Declare ``params`` on ``node`` and return their values; a bad override raises ConfigError naming it.

    ``renamed`` maps a former parameter name to the one that replaced it: an override of the former
    one is refused (rclpy would ignore it silently).
    """
    for old, new in (renamed or {}).items():
        if _override(node, old) is not None:
            raise ConfigError(f"parameter {old}: no longer exists; set {new} instead")
    table = {p.name: p for p in params}
    values: dict[str, Any] = {}
    for p in table.values():
        try:
            node.declare_parameter(p.name, p.default, p.descriptor())
        except (InvalidParameterTypeException, InvalidParameterValueException) as e:
            given = _override(node, p.name)
            raise ConfigError(f"parameter {p.name}: got {given!r}, expected {p.allowed()}") from e
        values[p.name] = p.check(node.get_parameter(p.name).value)

    def on_set(changes: Sequence[Any]) -> SetParametersResult:
        for c in changes:
            p = table.get(c.name)
            if p is None:
                continue
            try:  # (static parameters are read-only: rclpy refuses them before this callback)
                p.check(c.value)
            except ConfigError as e:
                return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def _override(node: Node, name: str) -> Any:
    """The value given for ``name`` on the command line or in a params file (for error messages)."""
    try:
        ov = node._parameter_overrides.get(name)  # noqa: SLF001 - rclpy keeps them here; for the error text only
        return ov.value if ov is not None else None
    except AttributeError:  # pragma: no cover
        return None


def described(rows: Iterable[Mapping[str, Any]], values: Mapping[str, Any], what: str,
              dynamic: Mapping[str, Param] | None = None) -> list[Param]:
    """One parameter per described setting (``MepConfig.describe()`` rows): its range, choices and doc, once.

    ``values`` gives each default (a variant's); ``dynamic`` replaces a setting by its own declaration
    (its range and default in ``values``). ``what`` names the settings' home in each description.
    """
    out = []
    for row in rows:
        name, value = row["name"], values[row["name"]]
        d = (dynamic or {}).get(name)
        if d is not None:
            out.append(Param(name, type(d.default)(value), d.description, d.min, d.max, d.choices, d.dynamic))
            continue
        if isinstance(value, float) and row["min"] is not None:
            bounds = (float(row["min"]), None if row["max"] is None else float(row["max"]))
        else:
            bounds = (row["min"], row["max"])
        out.append(Param(name, value, f"{row['doc']} ({what}.{name}: {row['allowed']})", *bounds,
                         choices=tuple(row["choices"])))
    return out


def current(node: Node, param: Param) -> Any:
    """The value of a dynamic parameter now (validated)."""
    return param.check(node.get_parameter(param.name).value)


#: How long an action server keeps a finished goal's result for a client that asks for it late. Every
#: status message of an action carries all kept goals, and a client spends ~13 us per goal per message
#: turning it into Python (measured, docs/ros.md): rclpy's default of 900 s made a client that ran 80
#: skills in a row spend 2.4 ms on each status message. Clients ask for the result when the goal is
#: accepted (mep_ros.client, rclcpp, the ros2 CLI), so a few seconds of margin suffice.
RESULT_TIMEOUT = Param("result_timeout", 5.0, "seconds an action keeps a finished goal's result for a client that "
                       "asks late (every status message carries the kept goals)", min=0.5, max=3600.0)

