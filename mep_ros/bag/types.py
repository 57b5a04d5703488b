"""The message types mep bags hold, in a rosbags typestore (pure Python, no ROS needed).

rosbags' Jazzy store has ``std_msgs/msg/String`` but not the service-introspection event type
``std_srvs/srv/Trigger_Event``; it is added here with the layout rosidl generates
(``service_msgs/ServiceEventInfo info``, ``Trigger_Request[<=1] request``,
``Trigger_Response[<=1] response``), so the CDR that rclpy publishes deserializes unchanged.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.base import Nodetype

STRING = "std_msgs/msg/String"
TRIGGER_EVENT = "std_srvs/srv/Trigger_Event"

_TRIGGER = {
    "std_srvs/srv/Trigger_Request": ([], [("structure_needs_at_least_one_member", (Nodetype.BASE, ("uint8", 0)))]),
    "std_srvs/srv/Trigger_Response": ([], [("success", (Nodetype.BASE, ("bool", 0))),
                                           ("message", (Nodetype.BASE, ("string", 0)))]),
    TRIGGER_EVENT: ([], [
        ("info", (Nodetype.NAME, "service_msgs/msg/ServiceEventInfo")),
        ("request", (Nodetype.SEQUENCE, ((Nodetype.NAME, "std_srvs/srv/Trigger_Request"), 1))),
        ("response", (Nodetype.SEQUENCE, ((Nodetype.NAME, "std_srvs/srv/Trigger_Response"), 1))),
    ]),
}


@lru_cache(maxsize=1)
def typestore() -> Any:
    """A Jazzy typestore that also knows ``std_srvs/srv/Trigger_*``."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(_TRIGGER)
    return ts


_SEP = "=" * 80


def msgdef(msgtype: str) -> str:
    """The ``ros2msg`` schema text of ``msgtype`` including its dependencies (MCAP registry format)."""
    ts = typestore()
    if msgtype.startswith("std_srvs/srv/Trigger_"):
        if msgtype == TRIGGER_EVENT:
            info, _ = ts.generate_msgdef("service_msgs/msg/ServiceEventInfo", ros_version=2)
            return "\n".join([
                "service_msgs/ServiceEventInfo info",
                "std_srvs/Trigger_Request[<=1] request",
                "std_srvs/Trigger_Response[<=1] response",
                _SEP, "MSG: service_msgs/ServiceEventInfo", info.rstrip("\n"),
                _SEP, "MSG: std_srvs/Trigger_Request", "uint8 structure_needs_at_least_one_member",
                _SEP, "MSG: std_srvs/Trigger_Response", "bool success", "string message", ""])
        if msgtype.endswith("_Request"):
            return "uint8 structure_needs_at_least_one_member\n"
        return "bool success\nstring message\n"
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    return text


def type_hash(msgtype: str) -> str:
    """A RIHS01 type hash of ``msgtype`` as rosbags computes it ('' when it cannot)."""
    try:
        return typestore().hash_rihs01(msgtype)
    except Exception:  # noqa: BLE001 - rosbags cannot hash /srv/ types; the recorder uses the live hash
        return ""
