"""recorder: writes every mep topic and service event, serialized, into a rosbag2-compatible MCAP bag.

It subscribes with ``raw=True`` (the CDR bytes go to the file without a decode/encode round
trip) to every topic under its namespace (by default its own: ``/mep``), which includes the
service-introspection event topics ``<service>/_service_event`` of every mep service, and
discovers new topics (e.g. services of newly learned skills) every ``discovery_period``
seconds. Each channel records the publishers' offered QoS, so latched topics replay latched.
See :mod:`mep_ros.bag.writer` for the file layout, chunking, rotation and crash behaviour.
Publishes ``recorder/status`` (latched JSON Reply with the recorded topics) on every change.
"""

from __future__ import annotations

import importlib
import os
import time
from typing import Any, Sequence

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from mep_msgs_py.messages import Reply, encode
from mep_msgs_py.qos import LATCHED
from mep_ros.bag.writer import BagWriter, qos_dict
from mep_ros.core.errors import BagError

from ._common import ALLOWED_DIRS_DOC, RateLimitedLog, allowed_dirs, confine, declare, run

NODE_NAME = "recorder"
STATUS_TOPIC = "recorder/status"
IGNORED = ("/rosout", "/parameter_events")


def _policy_name(p: Any) -> str:
    return getattr(p, "name", str(p)).lower()


def offered_qos(profile: Any) -> dict[str, Any]:
    """A rclpy QoSProfile as a rosbag2 metadata dict."""
    d = qos_dict(history=_policy_name(profile.history), depth=int(profile.depth),
                 reliability=_policy_name(profile.reliability), durability=_policy_name(profile.durability))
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


def get_message(msgtype: str) -> Any:
    """The Python class of ``pkg/msg/Type`` or ``pkg/srv/Type_Event`` (needed even for raw subscriptions)."""
    parts = msgtype.split("/")
    if len(parts) != 3 or parts[1] not in ("msg", "srv", "action"):
        raise BagError(f"unsupported message type name {msgtype!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError) as e:
        raise BagError(f"message type {msgtype!r} is not installed: {e}") from e


class Recorder(Node):
    """The recorder node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        stamp = time.strftime("%Y%m%d_%H%M%S")
        bag = str(declare(self, "bag_path", "", f"bag directory to create ('' = bags/mep_<timestamp>, e.g. "
                                                  f"bags/mep_{stamp})"))
        prefix = str(declare(self, "prefix", "", "record topics under this namespace ('' = the node's namespace)"))
        self.chunk_size = int(declare(self, "chunk_size", 32 * 1024, "MCAP chunk size in bytes (a crash loses "
                                                                       "at most one chunk)"))
        max_mb = float(declare(self, "max_file_mb", 64.0, "rotate to a new file after this many MiB"))
        max_s = float(declare(self, "max_file_seconds", 300.0, "rotate to a new file after this many seconds"))
        flush = float(declare(self, "flush_period", 0.25, "flush the open chunk to the OS at least this often (s)"))
        self.discovery_period = float(declare(self, "discovery_period", 0.5, "look for new topics this often (s)"))
        self.service_events = bool(declare(self, "service_events", True, "record <service>/_service_event topics"))
        if self.chunk_size < 1024 or max_mb <= 0 or max_s <= 0 or flush <= 0 or self.discovery_period <= 0:
            raise BagError("recorder: chunk_size >= 1024 and positive max_file_mb, max_file_seconds, "
                           "flush_period, discovery_period are required")
        ns = self.get_namespace()
        self.prefix = (prefix or ns).rstrip("/")
        if self.prefix and not self.prefix.startswith("/"):
            self.prefix = "/" + self.prefix
        self.bag_path = confine(bag or f"bags/mep_{stamp}", allowed_dirs(declare(self, "allowed_dirs", "",
                                                                                ALLOWED_DIRS_DOC)), "bag_path")
        self.writer = BagWriter(self.bag_path, chunk_size=self.chunk_size, max_file_bytes=int(max_mb * 2**20),
                                max_file_seconds=max_s, flush_period=flush)
        self.subs: dict[str, Any] = {}
        self.errors = RateLimitedLog(self)
        self.pub_status = self.create_publisher(String, STATUS_TOPIC, LATCHED)
        self.create_timer(self.discovery_period, self.discover)
        self.create_timer(min(0.1, flush), self.writer.tick)
        self.discover()
        self.get_logger().info(f"recording {self.prefix or '/'}/** to {self.bag_path} (pid {os.getpid()})")

    def wanted(self, topic: str) -> bool:
        if topic in IGNORED:
            return False
        if self.prefix and not (topic.startswith(self.prefix + "/")):
            return False
        if topic.endswith("/_service_event") and not self.service_events:
            return False
        return True

    def discover(self) -> None:
        """Subscribe to topics that appeared since the last look."""
        changed = False
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or not self.wanted(topic) or not types:
                continue
            msgtype = types[0]
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            try:
                self._subscribe(topic, msgtype, infos)
                changed = True
            except Exception as e:  # noqa: BLE001 - one odd topic must not stop the recording
                self.errors.warn(f"cannot record {topic} ({msgtype}): {e}")
                self.subs[topic] = None
        if changed:
            self.pub_status.publish(String(data=encode(Reply(ok=True, message=str(self.bag_path), data={
                "topics": sorted(t for t, s in self.subs.items() if s is not None),
                "bag": str(self.bag_path)}))))

    def _subscribe(self, topic: str, msgtype: str, infos: list[Any]) -> None:
        profiles = [offered_qos(i.qos_profile) for i in infos]
        latched = any(p["durability"] == "transient_local" for p in profiles)
        best_effort = all(p["reliability"] == "best_effort" for p in profiles)
        keep_all = any(p["history"] == "keep_all" for p in profiles)
        depth = max([p["depth"] for p in profiles] + [1])
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL if keep_all else HistoryPolicy.KEEP_LAST,
            depth=max(depth, 1000),
            reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        # Record one profile per distinct offer (rosbag2 stores the list of publishers' offers).
        uniq: list[dict[str, Any]] = []
        for p in profiles:
            if p not in uniq:
                uniq.append(p)
        live_hash = str(getattr(infos[0], "topic_type_hash", "") or "")
        if not live_hash.startswith("RIHS01_"):
            live_hash = ""
        self.writer.add_topic(topic, msgtype, uniq, live_hash)
        cls = get_message(msgtype)

        def on_msg(data: bytes, _topic: str = topic) -> None:
            try:
                self.writer.write(_topic, time.time_ns(), data)
            except Exception as e:  # noqa: BLE001
                self.errors.warn(f"write failed on {_topic}: {e}")

        self.subs[topic] = self.create_subscription(cls, topic, on_msg, qos, raw=True)

    def on_shutdown(self) -> None:
        """Finish the bag (called by main on Ctrl-C / SIGTERM)."""
        self.writer.close()
        self.get_logger().info(f"bag {self.bag_path}: {self.writer.count} messages in {len(self.writer.files)} file(s)")


def _executor() -> Any:
    kind = os.environ.get("MEP_RECORDER_EXECUTOR", "events")
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except Exception:  # noqa: BLE001 - fall back to the standard one
            pass
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros recorder``, ``python -m mep_ros.nodes.recorder``)."""
    return run(NODE_NAME, Recorder, args, _executor)


if __name__ == "__main__":
    raise SystemExit(main())
