"""recorder: writes every mep topic, service event and action topic, typed, into a
rosbag2-compatible MCAP bag.

It subscribes with ``raw=True`` (the CDR bytes go to the file without a decode/encode round
trip) to every topic under its namespace (by default its own: ``/mep``): the typed mep topics,
the service-introspection event topics ``<service>/_service_event`` (``pkg/srv/X_Event``) and
the action topics ``<action>/_action/feedback`` (``pkg/action/X_FeedbackMessage``) and
``<action>/_action/status`` (``action_msgs/msg/GoalStatusArray``). Parameters ``extra_topics``
and ``topic_regex`` add topics outside the namespace (a robot's own topics), of any installed
type; types come from the graph. New topics are discovered every ``discovery_period`` seconds.
Each channel carries the full ``ros2msg`` schema (:mod:`mep_ros.bag.types`) and the publishers'
offered QoS, so latched topics replay latched. See :mod:`mep_ros.bag.writer` for the file
layout, chunking, rotation, crash behaviour and bounds: ``max_message_kb`` (a longer message is
refused and counted), ``max_total_mb`` and ``max_files`` (the bag stops growing, later messages
are counted as dropped). Publishes ``recorder/status`` (``mep_msgs/msg/RecorderStatus``,
latched) whenever the set of recorded topics changes, and at most once a second while the
refused/dropped counts change or when the bag stops (also logged, rate-limited).
A world's ``world/transitions`` that DDS dropped are fetched from its ``world/history`` and written
once (parameter ``fill_gaps``; :mod:`mep_ros.ros.recording.gaps`); what the history no longer held
is counted (``RecorderStatus.unrecovered``). Beside it, each world's own record (its
``world/history``, each seq once, the topic a hint only) is copied to ``<world>/world/record``
(parameter ``world_record``): that is what ``mep bag learn`` learns, by the live intake's rules, so
a forged copy on the topic is recorded as it came (for who analyses the bag) and never learned
(docs/bags.md).
"""

from __future__ import annotations

import os
import re
import sys
import time
from typing import Any, Sequence

from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from mep_msgs.msg import RecorderStatus, Transition
from mep_msgs.srv import History
from mep_msgs_py.qos import LATCHED
from mep_msgs_py.values import stamp
from mep_ros.bag.types import MEP_TOPICS, WORLD_RECORD, suffix_of
from mep_ros.bag.types import message_class as get_message
from mep_ros.bag.writer import BagWriter, qos_dict
from mep_ros.client import SERVICE_QOS
from mep_ros.core.errors import ConfigError
from mep_ros.ros.process.params import declare
from mep_ros.ros.process.paths import allowed_dirs, confine, open_folder
from mep_ros.ros.process.runtime import RateLimitedLog, run, steady_timer
from mep_ros.ros.recording.gaps import BATCH, RecordGaps, WorldRecord
from mep_ros.ros.recording.params import PARAMS
from mep_ros.ros.recording.qos import distinct, offered_qos, reader_qos

NODE_NAME = "recorder"
STATUS_TOPIC = "recorder/status"
IGNORED = ("/rosout", "/parameter_events")
ACTION_TOPICS = ("/_action/feedback", "/_action/status")
TRANSITION_TYPE = "mep_msgs/msg/Transition"
#: seconds a world/history call may take before it counts as not answered
HISTORY_TIMEOUT = 10.0


def topic_list(text: str) -> list[str]:
    """The names of parameter ``extra_topics`` (comma- or space-separated)."""
    return [t for t in re.split(r"[,\s]+", str(text)) if t]


class Recorder(Node):
    """The recorder node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = declare(self, PARAMS)
        stamp_text = time.strftime("%Y%m%d_%H%M%S")
        self.chunk_size = int(p["chunk_size"])
        self.discovery_period = float(p["discovery_period"])
        self.service_events = bool(p["service_events"])
        self.action_topics = bool(p["action_topics"])
        ns = self.get_namespace()
        self.prefix = (p["prefix"] or ns).rstrip("/")
        if self.prefix and not self.prefix.startswith("/"):
            self.prefix = "/" + self.prefix
        self.extra = {self.resolve_topic_name(t) for t in topic_list(p["extra_topics"])}
        try:
            self.regex = re.compile(p["topic_regex"]) if p["topic_regex"] else None
        except re.error as e:
            raise ConfigError(
                f"parameter topic_regex: {p['topic_regex']!r} is not a regular expression: {e}"
            ) from e
        bag, allowed = p["bag_path"] or f"bags/mep_{stamp_text}", allowed_dirs(p["allowed_dirs"])
        self.bag_path = confine(bag, allowed, "parameter bag_path")
        # opened from the allowed folder with no symlink followed: every bag file is made relative
        # to it
        self.writer = BagWriter(
            self.bag_path,
            chunk_size=self.chunk_size,
            max_file_bytes=int(p["max_file_mb"] * 2**20),
            max_file_seconds=float(p["max_file_seconds"]),
            flush_period=float(p["flush_period"]),
            dir_fd=open_folder(bag, allowed, "parameter bag_path", create=True),
            max_message_bytes=int(p["max_message_kb"] * 1024),
            max_total_bytes=int(p["max_total_mb"] * 2**20),
            max_files=int(p["max_files"]),
        )
        self.reported: tuple[Any, ...] = ()
        self.fill_gaps = bool(p["fill_gaps"])
        self.fill_from_oldest = bool(p["fill_from_oldest"])
        self.world_record = bool(p["world_record"])
        # bag topic written from a world's history -> (RecordGaps of world/transitions or
        # WorldRecord of world/record, the world's history client)
        self.fetchers: dict[str, tuple[Any, Any]] = {}
        self.pending: dict[str, tuple[Any, float]] = {}  # bag topic -> (history call, when sent)
        self.subs: dict[str, Any] = {}
        self.errors = RateLimitedLog(self)
        self.pub_status = self.create_publisher(RecorderStatus, STATUS_TOPIC, LATCHED)
        # steady: not stopped by use_sim_time
        steady_timer(self, self.discovery_period, self.discover)
        self.last_report = 0.0
        steady_timer(self, min(0.1, float(p["flush_period"])), self.tick)
        self.discover()
        extra = f" and {len(self.extra)} extra topic(s)" if self.extra else ""
        extra += f" and topics matching {self.regex.pattern!r}" if self.regex else ""
        self.get_logger().info(
            f"recording {self.prefix or '/'}/**{extra} to {self.bag_path} (pid {os.getpid()})"
        )

    def wanted(self, topic: str) -> bool:
        """Whether ``topic`` (a full name) is to be recorded."""
        if topic in IGNORED or topic == self.resolve_topic_name(STATUS_TOPIC):
            return False
        # the recorder's own copy of a world's history: never from the wire
        if topic.endswith("/" + WORLD_RECORD):
            return False
        if topic in self.extra or (self.regex is not None and self.regex.fullmatch(topic)):
            return True
        if self.prefix and not topic.startswith(self.prefix + "/"):
            return False
        if topic.endswith("/_service_event"):
            return self.service_events
        if "/_action/" in topic:
            return self.action_topics and topic.endswith(ACTION_TOPICS)
        return True

    def discover(self) -> None:
        """Subscribe to topics that appeared since the last look."""
        changed = False
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or not self.wanted(topic) or not types:
                continue
            msgtype = types[0]
            expected = (
                MEP_TOPICS.get(suffix_of(topic) or "")
                if topic.startswith(self.prefix + "/")
                else None
            )
            if expected is not None and expected != msgtype:
                # a mep topic is recorded with its own type only: a stranger publishing another type
                # on it first must not take the channel (the real publisher's messages would then be
                # lost)
                if expected not in types:
                    self.errors.warn(
                        f"not recording {topic} yet: offered as {', '.join(types)}, not {expected}"
                    )
                    continue
                msgtype = expected
            infos = [i for i in self.get_publishers_info_by_topic(topic) if i.topic_type == msgtype]
            if not infos:
                continue
            try:
                self._subscribe(topic, msgtype, infos)
                changed = True
            except Exception as e:  # one odd topic must not stop the recording
                self.errors.warn(f"cannot record {topic} ({msgtype}): {e}")
                self.subs[topic] = None
        if changed:
            self.publish_status()

    def recorded(self) -> list[str]:
        """The topics subscribed so far."""
        return sorted(t for t, s in self.subs.items() if s is not None)

    def counts(self) -> tuple[Any, ...]:
        """What the status reports besides the topics: (stopped, oversized, dropped, recovered,
        unrecovered)."""
        w = self.writer
        gaps = [g for g, _ in self.fetchers.values() if isinstance(g, RecordGaps)]
        return (
            w.stopped,
            w.oversized,
            w.dropped,
            sum(g.recovered for g in gaps),
            sum(g.unrecovered for g in gaps),
        )

    def records(self) -> tuple[int, int]:
        """Steps copied into the worlds' records, and those gone from a history before they were
        copied."""
        recs = [r for r, _ in self.fetchers.values() if isinstance(r, WorldRecord)]
        return sum(r.copied for r in recs), sum(r.missed for r in recs)

    def publish_status(self) -> None:
        w = self.writer
        self.reported = self.counts()
        self.pub_status.publish(
            RecorderStatus(
                stamp=stamp(),
                bag=str(self.bag_path),
                topics=self.recorded(),
                messages=int(w.count),
                oversized=w.oversized,
                dropped=w.dropped,
                stopped=w.stopped,
                recovered=self.reported[3],
                unrecovered=self.reported[4],
            )
        )

    def tick(self) -> None:
        """Timer: flush/rotate the bag; fill gaps from the worlds' histories; say (log and status,
        at a bounded rate) when the bag stops, refuses messages or misses steps."""
        self.writer.tick()
        self.fill()
        w = self.writer
        now = self.counts()
        if now != self.reported and time.monotonic() - self.last_report >= 1.0:
            before = self.reported or ("", 0, 0, 0, 0)
            if w.stopped and w.stopped != before[0]:
                self.get_logger().warning(f"bag {self.bag_path} stopped growing: {w.stopped}")
            if now[1:3] != before[1:3]:
                self.errors.warn(
                    f"bag {self.bag_path}: {w.oversized} oversized message(s) refused (parameter "
                    f"max_message_kb), {w.dropped} dropped after the bag stopped"
                )
            if now[4] != before[4]:
                self.errors.warn(
                    f"bag {self.bag_path}: {now[4]} world step(s) lost by DDS and gone from the "
                    f"world's history before they could be fetched"
                )
            self.last_report = time.monotonic()
            self.publish_status()

    def fill(self) -> None:
        """Ask each world's history for what its topic lost (one call per world at a time), write
        what came."""
        for topic, (gaps, client) in self.fetchers.items():
            call = self.pending.get(topic)
            if call is not None:
                fut, sent = call
                if fut.done():
                    del self.pending[topic]
                    self._write_fetched(topic, gaps, fut.result())
                elif time.monotonic() - sent > HISTORY_TIMEOUT:
                    del self.pending[topic]
                    client.remove_pending_request(fut)
                    gaps.failed()
                continue
            req = gaps.request()
            if req is None or not client.service_is_ready():
                continue
            self.pending[topic] = (
                client.call_async(History.Request(from_seq=req[0], max_count=req[1])),
                time.monotonic(),
            )
            gaps.sent()

    def _write_fetched(self, topic: str, gaps: Any, res: Any) -> None:
        if res is None or res.reply.code != 0:
            gaps.failed()
            return
        by_seq = {int(t.seq): t for t in res.transitions}
        write = gaps.answered(res.session, int(res.first_seq), int(res.last_seq), by_seq)
        # a world record: its channel once it has a step
        if write and topic not in self.writer.topics:
            self.writer.add_topic(topic, TRANSITION_TYPE, [qos_dict(depth=BATCH)])
        for seq in write:
            try:
                self.writer.write(topic, time.time_ns(), serialize_message(by_seq[seq]))
            except Exception as e:
                self.errors.warn(f"write failed on {topic}: {e}")

    def _subscribe(self, topic: str, msgtype: str, infos: list[Any]) -> None:
        cls = get_message(msgtype)
        profiles = [offered_qos(i.qos_profile) for i in infos]
        transitions = msgtype == TRANSITION_TYPE and topic.endswith("/world/transitions")
        qos = reader_qos(profiles, shallow=self.world_record and transitions)
        uniq = distinct(profiles)
        live_hash = str(getattr(infos[0], "topic_type_hash", "") or "")
        if not live_hash.startswith("RIHS01_"):
            live_hash = ""
        self.writer.add_topic(topic, msgtype, uniq, live_hash)

        gaps = record = None
        if transitions and (self.fill_gaps or self.world_record):
            history = self.create_client(
                History, topic[: -len("transitions")] + "history", qos_profile=SERVICE_QOS
            )
            if self.fill_gaps:
                gaps = RecordGaps(from_oldest=self.fill_from_oldest)
                self.fetchers[topic] = (gaps, history)
            if self.world_record:
                record = WorldRecord()
                # a channel at its 1st step
                self.fetchers[topic[: -len("transitions")] + "record"] = (
                    record,
                    history,
                )

        def on_msg(data: bytes, _topic: str = topic) -> None:
            if self.writer.max_message_bytes and len(data) > self.writer.max_message_bytes:
                # refused and counted, never decoded (a flood of big ones is cheap)
                self.writer.write(_topic, 0, data)
                return
            if gaps is not None or record is not None:
                try:
                    t = deserialize_message(data, Transition)
                    if record is not None:
                        record.hint(t.session, int(t.seq))
                    if gaps is not None and not gaps.seen(t.session, int(t.seq)):
                        return  # written from the world's history already
                except Exception:  # not a transition after all: recorded as it came
                    pass
            try:
                self.writer.write(_topic, time.time_ns(), data)
            except Exception as e:
                self.errors.warn(f"write failed on {_topic}: {e}")

        self.subs[topic] = self.create_subscription(cls, topic, on_msg, qos, raw=True)

    def on_shutdown(self) -> None:
        """Finish the bag (called by main on Ctrl-C / SIGTERM)."""
        self.writer.close()
        w = self.writer
        text = f"bag {self.bag_path}: {w.count} messages in {len(w.files)} file(s)"
        if w.oversized or w.dropped or w.stopped:
            text += f"; {w.oversized} oversized refused, {w.dropped} dropped" + (
                f" ({w.stopped})" if w.stopped else ""
            )
        _, _, _, recovered, unrecovered = self.counts()
        if recovered or unrecovered:
            text += f"; {recovered} world step(s) fetched from the history, {unrecovered} lost"
        copied, missed = self.records()
        if copied or missed:
            text += f"; world record: {copied} step(s) copied" + (
                f", {missed} gone from the history first" if missed else ""
            )
        if self.context.ok():
            self.get_logger().info(text)
        else:  # after Ctrl-C the context is gone and the logger cannot reach /rosout
            print(f"[recorder] {text}", file=sys.stderr, flush=True)


def _executor() -> Any:
    kind = os.environ.get("MEP_RECORDER_EXECUTOR", "events")
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor()
        except Exception:  # fall back to the standard one
            pass
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros recorder``, ``python -m mep_ros.nodes.recorder``)."""
    return run(NODE_NAME, Recorder, args, _executor)


if __name__ == "__main__":
    raise SystemExit(main())
