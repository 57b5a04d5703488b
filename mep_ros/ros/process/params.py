"""Node parameters declared once, each a core :class:`~mep_ros.core.params.Spec` (default, range,
doc) under a name.

A parameter is static (read at start and declared read-only: a later ``set`` is refused by rclpy
with "Trying to set a read-only parameter", so nothing claims success and is then ignored) unless
declared ``dynamic`` (read at every use, bounded by its range). Its ROS descriptor carries the
spec's range and doc; a wrong value is refused by the spec, in its one shape:
``<node>.<name>: got <value>; allowed: <what> (default <default>)``. rclpy's own ``use_sim_time`` is
fixed at start too (:func:`refuse_timing_changes`, applied by :func:`declare`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from mep_ros.core.errors import ConfigError
from mep_ros.core.params import Spec, number


@dataclass(frozen=True)
class Param:
    """One node parameter: its name, its :class:`Spec` (whose default's type is the parameter's
    type) and whether it may change while the node runs."""

    name: str
    spec: Spec
    dynamic: bool = False

    @property
    def default(self) -> Any:
        return self.spec.default

    def check(self, value: Any, node: str) -> Any:
        """``value`` if allowed (an int widened for a float parameter), else :class:`ConfigError`
        naming ``<node>.<name>``, the value and what is allowed."""
        return self.spec.check(value, f"{node}.{self.name}")

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor: the doc with what is allowed, read-only unless dynamic, the range
        (closed: an open bound is refused by :meth:`check`)."""
        s = self.spec
        d = ParameterDescriptor(
            description=f"{s.doc} (allowed: {s.allowed()}; default {s.default!r})",
            read_only=not self.dynamic,
        )
        if s.min is None and s.max is None:
            return d
        if s.kind == "int":
            d.integer_range = [
                IntegerRange(
                    from_value=int(s.min if s.min is not None else -(2**63)),
                    to_value=int(s.max if s.max is not None else 2**63 - 1),
                    step=0,
                )
            ]
        elif s.kind == "float":
            d.floating_point_range = [
                FloatingPointRange(
                    from_value=s.min if s.min is not None else -1e308,
                    to_value=s.max if s.max is not None else 1e308,
                    step=0.0,
                )
            ]
        return d


def declare(
    node: Node, params: Iterable[Param], renamed: Mapping[str, str] | None = None
) -> dict[str, Any]:
    """Declare ``params`` on ``node`` and return their values; a bad override raises ConfigError
    naming it.

    ``renamed`` maps a former parameter name to the one that replaced it: an override of the former
    one is refused (rclpy would ignore it silently).
    """
    owner = node.get_name()
    refuse_timing_changes(node)
    for old, new in (renamed or {}).items():
        if _override(node, old) is not None:
            raise ConfigError(f"{owner}.{old}: no longer exists; set {new} instead")
    table = {p.name: p for p in params}
    values: dict[str, Any] = {}
    for p in table.values():
        try:
            node.declare_parameter(p.name, p.default, p.descriptor())
        except (InvalidParameterTypeException, InvalidParameterValueException) as e:
            raise ConfigError(p.spec.refusal(f"{owner}.{p.name}", _override(node, p.name))) from e
        values[p.name] = p.check(node.get_parameter(p.name).value, owner)

    def on_set(changes: Sequence[Any]) -> SetParametersResult:
        for c in changes:
            p = table.get(c.name)
            if p is None:
                continue
            try:  # (static parameters are read-only: rclpy refuses them before this callback)
                p.check(c.value, owner)
            except ConfigError as e:
                return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


#: rclpy's own parameters that change how a node keeps time: taken at start only.
#: ``use_sim_time:=true`` set by a peer while the node runs would move its ROS clock to /clock: with
#: no /clock its action servers' result expiry and every timer on that clock stop (the nodes' own
#: housekeeping timers are steady anyway, :func:`~mep_ros.ros.process.runtime.steady_timer`).
FIXED_AT_START = ("use_sim_time",)


def refuse_timing_changes(node: Node) -> None:
    """Refuse, with one line naming the parameter, a change of :data:`FIXED_AT_START` while ``node``
    runs (a value given at start, ``-p use_sim_time:=true``, is the operator's and stays)."""
    owner = node.get_name()

    def on_set(changes: Sequence[Any]) -> SetParametersResult:
        for c in changes:
            if c.name in FIXED_AT_START:
                return SetParametersResult(
                    successful=False,
                    reason=(
                        f"{owner}.{c.name}: set at start only (--ros-args -p {c.name}:=...); a "
                        "change while the node runs is refused (it would move the node's clock to "
                        "/clock)"
                    ),
                )
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def _override(node: Node, name: str) -> Any:
    """The value given for ``name`` on the command line or in a params file (for error messages)."""
    try:
        ov = node._parameter_overrides.get(name)  # rclpy keeps them here; for the error text only
        return ov.value if ov is not None else None
    except AttributeError:  # pragma: no cover
        return None


def current(node: Node, param: Param) -> Any:
    """The value of a dynamic parameter now (validated)."""
    return param.check(node.get_parameter(param.name).value, node.get_name())


#: How long an action server keeps a finished goal's result for a client that asks for it late.
#: Every status message of an action carries all kept goals, and a client spends ~13 us per goal per
#: message turning it into Python (measured, docs/ros.md): rclpy's default of 900 s made a client
#: that ran 80 skills in a row spend 2.4 ms on each status message. Clients ask for the result when
#: the goal is accepted (mep_ros.client, rclcpp, the ros2 CLI), so a few seconds of margin suffice.
RESULT_TIMEOUT = Param(
    "result_timeout",
    number(
        5.0,
        "seconds an action keeps a finished goal's result for a client "
        "that asks late (every status message carries the kept goals)",
        min=0.5,
        max=3600.0,
    ),
)
