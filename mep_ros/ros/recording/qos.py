"""The QoS of a recorded topic: its publishers' offers as rosbag2 metadata, and the reader that
keeps up with them (latched topics replay latched)."""

from __future__ import annotations

from typing import Any, Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mep_msgs_py.qos import HINTS, LOSSLESS
from mep_ros.bag.writer import qos_dict


def _policy_name(p: Any) -> str:
    return getattr(p, "name", str(p)).lower()


def offered_qos(profile: Any) -> dict[str, Any]:
    """A rclpy QoSProfile as a rosbag2 metadata dict."""
    d = qos_dict(
        history=_policy_name(profile.history),
        depth=int(profile.depth),
        reliability=_policy_name(profile.reliability),
        durability=_policy_name(profile.durability),
    )
    for key in ("deadline", "lifespan", "liveliness_lease_duration"):
        dur = getattr(profile, key, None)
        ns = getattr(dur, "nanoseconds", None)
        if ns is not None and 0 < ns < 9223372036854775807:
            d[key] = {"sec": int(ns // 10**9), "nsec": int(ns % 10**9)}
    d["liveliness"] = _policy_name(profile.liveliness)
    if d["liveliness"] in ("system_default", "unknown", "best_available"):
        d["liveliness"] = "automatic"
    for k in ("history", "reliability", "durability"):
        if d[k] in ("system_default", "unknown", "best_available"):
            d[k] = {"history": "keep_last", "reliability": "reliable", "durability": "volatile"}[k]
    return d


def reader_qos(profiles: Sequence[dict[str, Any]], shallow: bool) -> QoSProfile:
    """The reader of a topic offered with ``profiles`` (:func:`offered_qos`); ``shallow``: as deep
    as the skill server's hint reader (a world's transitions when its record comes from its
    history).

    Discovery does not carry the writer's depth (rclpy reports 0), and a transient-local writer
    replays its whole history to a late joiner at once (world/transitions: up to LOSSLESS.depth,
    10,000): a reader shallower than that lost the middle of the replay when a restarted recorder
    joined during training (1,000 deep: 582 of 1,793 replayed transitions, in CI). With ``shallow``
    the topic copies are kept for who analyses the wire, and a reader as shallow as the skill
    server's keeps what a flood of big messages can leave in this node at HINTS.depth samples.
    """
    latched = any(p["durability"] == "transient_local" for p in profiles)
    best_effort = all(p["reliability"] == "best_effort" for p in profiles)
    keep_all = any(p["history"] == "keep_all" for p in profiles)
    depth = max([p["depth"] for p in profiles] + [1])
    floor = LOSSLESS.depth if latched else 1000
    if shallow:
        floor = depth = HINTS.depth
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
        depth=max(depth, floor),
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def distinct(profiles: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One profile per distinct offer (rosbag2 stores the list of publishers' offers)."""
    uniq: list[dict[str, Any]] = []
    for p in profiles:
        if p not in uniq:
            uniq.append(p)
    return uniq
