"""The rosbags typestore that reads mep bags: Jazzy's standard types plus a bag's own schemas.

rosbags (0.11) files ``pkg/srv/X`` under ``pkg/srv/msg/X``; :func:`register_schema` registers the
bag's schemas and also adds each such type under its real name, so ``deserialize_cdr(raw,
"mep_msgs/srv/Act_Event")`` works. Nothing here imports rclpy.
"""

from __future__ import annotations

from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mep_ros.core.errors import BagError


def jazzy() -> Any:
    """A fresh rosbags typestore of ROS 2 Jazzy's standard types."""
    return get_typestore(Stores.ROS2_JAZZY)


def types_of_schema(text: str, msgtype: str) -> dict[str, Any]:
    """rosbags type definitions of one schema text, with ``pkg/srv/X`` types also under their real
    names."""
    typs = dict(get_types_from_msg(text, msgtype))
    for key in list(typs):
        if "/srv/msg/" in key:
            typs.setdefault(key.replace("/srv/msg/", "/srv/"), typs[key])
    return typs


def _wire(value: Any) -> Any:
    """A rosbags field list with the aliases of one byte (char, byte = uint8) made equal, tuples as
    lists."""
    if isinstance(value, (list, tuple)):
        return [_wire(v) for v in value]
    return "uint8" if value in ("char", "byte", "octet") else value


def register_schema(ts: Any, text: str, msgtype: str) -> None:
    """Register a bag schema in rosbags typestore ``ts`` (see the module doc for service names).

    A type ``ts`` already has with the same fields is kept as it is (a schema may lack its
    constants, or word them differently); one with other fields is a conflict, named in the
    BagError."""
    try:
        typs = types_of_schema(text, msgtype)
    except Exception as e:  # rosbags raises TypesysError and parser errors
        raise BagError(f"schema of {msgtype} does not parse: {e}") from e
    for name in list(typs):
        have = ts.fielddefs.get(name)
        if have is not None and have != typs[name]:
            if _wire(have[1]) != _wire(typs[name][1]):
                raise BagError(
                    f"schema of {msgtype}: type {name} has other fields than the known {name}"
                )
            del typs[name]
    try:
        ts.register(typs)
    except Exception as e:
        raise BagError(f"schema of {msgtype} conflicts with a known type: {e}") from e
