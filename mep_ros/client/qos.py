"""The QoS of every mep service and action client: deep request queues, so a burst of calls is
kept."""

from __future__ import annotations

from typing import Any

from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mep_msgs_py.qos import EVENTS

#: QoS of every mep service and service client (both ends use it). The ROS default (reliable,
#: KEEP_LAST 10) silently drops requests beyond ~10 in flight: a burst of 1,000 ``call_async``
#: calls got 22 answers and 978 never came back. A depth of 1,000 on the client's request writer
#: and the server's request reader keeps a burst of 1,000 (tested in test/nodes/test_load.py);
#: beyond that the oldest requests are dropped and their callers time out.
SERVICE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def action_client(node: Node, action_type: Any, name: str, **kw: Any) -> ActionClient:
    """An rclpy ActionClient whose goal, result and cancel requests use :data:`SERVICE_QOS` (bursts
    are kept).

    Its feedback reader is as deep as the server's feedback writer (``EVENTS``, 1,000): rclpy's
    default of 10 lost the middle of a burst when the client fell behind (CI: 7 of 13 per-step
    feedbacks, the newest kept, on a loaded machine).
    """
    kw.setdefault("feedback_sub_qos_profile", EVENTS)
    return ActionClient(
        node,
        action_type,
        name,
        goal_service_qos_profile=SERVICE_QOS,
        result_service_qos_profile=SERVICE_QOS,
        cancel_service_qos_profile=SERVICE_QOS,
        **kw,
    )
