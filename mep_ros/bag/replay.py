"""``mep bag replay``: a bag's topics republished (raw CDR) with their recorded QoS and timing.

The one bag tool that needs rclpy; it imports it when it runs.
"""

from __future__ import annotations

import time
from typing import Any

from mep_ros.core.errors import BagError

from .types import WORLD_RECORD, suffix_of


def _qos_profile(q: Any) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL
        if q.history.name.lower() == "keep_all"
        else HistoryPolicy.KEEP_LAST,
        depth=max(int(q.depth), 1)
        if q.durability.name.lower() == "transient_local"
        else max(int(q.depth), 1000),
        reliability=(
            ReliabilityPolicy.BEST_EFFORT
            if q.reliability.name.lower() == "best_effort"
            else ReliabilityPolicy.RELIABLE
        ),
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL
            if q.durability.name.lower() == "transient_local"
            else DurabilityPolicy.VOLATILE
        ),
    )


def replay(
    path: str,
    rate: float = 1.0,
    namespace: str | None = None,
    topics: list[str] | None = None,
    service_events: bool = False,
    wait: float = 1.0,
    context: Any = None,
) -> dict[str, Any]:
    """Republish a bag's topics (raw CDR) with the recorded QoS and timing; returns counts per
    topic."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from .reader import Bag
    from .types import message_class as get_message

    own = context is None
    if own:
        context = rclpy.Context()
        rclpy.init(context=context, args=[])
    node = rclpy.create_node("mep_bag_replay", context=context, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    counts: dict[str, int] = {}
    try:
        with Bag(path) as b:
            conns = [
                c
                for c in b.connections
                if (topics is None or c.topic in topics)
                and (service_events or not c.topic.endswith("/_service_event"))
                and (topics is not None or "/_action/" not in c.topic)
                and not c.topic.endswith("/recorder/status")
                and (topics is not None or suffix_of(c.topic) != WORLD_RECORD)
            ]
            if not conns:
                raise BagError(f"{path}: nothing to replay")
            prefix = _common_prefix([c.topic for c in conns])
            pubs: dict[str, Any] = {}
            for c in conns:
                out = c.topic
                if namespace is not None and prefix and out.startswith(prefix + "/"):
                    out = namespace.rstrip("/") + out[len(prefix) :]
                qos = (
                    c.ext.offered_qos_profiles[0]
                    if getattr(c.ext, "offered_qos_profiles", None)
                    else None
                )
                prof = _qos_profile(qos) if qos is not None else 10
                pubs[c.topic] = (node.create_publisher(get_message(c.msgtype), out, prof), out)
                counts[out] = 0
            end = time.monotonic() + wait  # until every topic has a subscriber, or wait seconds
            while time.monotonic() < end and not all(
                p.get_subscription_count() for p, _o in pubs.values()
            ):
                ex.spin_once(timeout_sec=0.05)
            start_wall = time.monotonic()
            first = None
            for topic, _type, t, raw in b.messages([c.topic for c in conns]):
                if first is None:
                    first = t
                if rate > 0:
                    due = start_wall + (t - first) / 1e9 / rate
                    while (left := due - time.monotonic()) > 0:
                        ex.spin_once(timeout_sec=min(left, 0.05))
                pub, out = pubs[topic]
                pub.publish(raw)
                counts[out] += 1
            end = time.monotonic() + 0.5
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        if own:
            rclpy.try_shutdown(context=context)
    return counts


def _common_prefix(topics: list[str]) -> str:
    parts = [t.split("/")[1:2] for t in topics]
    first = {p[0] for p in parts if p}
    return "/" + first.pop() if len(first) == 1 else ""
