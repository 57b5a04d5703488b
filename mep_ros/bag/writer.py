"""A rosbag2-compatible MCAP bag writer built for crash safety (no ROS needed).

Layout of a bag directory::

    <bag>/metadata.yaml          rosbag2 metadata (version 9, storage_identifier mcap)
    <bag>/<name>_0.mcap          finished files
    <bag>/<name>_3.mcap.active   the file being written (renamed when finished)

Each file: MCAP profile ``ros2``, schemas ``ros2msg`` with their dependencies, channels with
``cdr`` encoding and ``offered_qos_profiles`` metadata (so a latched topic replays latched),
zstd chunks of ``chunk_size`` bytes (small: a crash loses at most one chunk), a chunk flush at
least every ``flush_period`` seconds, and rotation to a new file after ``max_file_bytes`` or
``max_file_seconds``. After each flush everything written is in the OS's page
cache even if the process is killed with SIGKILL; ``mep bag recover`` salvages the rest.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer

from mep_ros.core.errors import BagError

from .types import msgdef, type_hash

INFINITE = {"sec": 9223372036, "nsec": 854775807}
ZERO = {"sec": 0, "nsec": 0}
ACTIVE = ".active"


def qos_dict(history: str = "keep_last", depth: int = 10, reliability: str = "reliable",
             durability: str = "volatile") -> dict[str, Any]:
    """One rosbag2 (metadata v9) QoS profile; every key present (rosbag2's decoder requires them all)."""
    return {"history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
            "deadline": dict(INFINITE), "lifespan": dict(INFINITE), "liveliness": "automatic",
            "liveliness_lease_duration": dict(INFINITE), "avoid_ros_namespace_conventions": False}


def dump_qos(profiles: list[dict[str, Any]]) -> str:
    """The YAML string stored in a channel's ``offered_qos_profiles`` metadata."""
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False).strip()


@dataclass
class Topic:
    """A topic registered in the bag."""

    name: str
    msgtype: str
    qos: list[dict[str, Any]]
    msgdef: str
    type_hash: str
    count: int = 0
    channel_id: int = -1


@dataclass
class _File:
    path: Path
    writer: Writer
    stream: Any
    opened: float
    count: int = 0
    start_ns: int = 0
    end_ns: int = 0


@dataclass
class FileInfo:
    """A finished file."""

    path: str
    count: int
    start_ns: int
    end_ns: int


class BagWriter:
    """Write a bag directory; see the module doc. Not thread-safe (callers serialise)."""

    def __init__(self, path: str | os.PathLike[str], *, chunk_size: int = 32 * 1024,
                 max_file_bytes: int = 64 * 1024 * 1024, max_file_seconds: float = 300.0,
                 flush_period: float = 0.25, compression: str = "zstd", library: str = "mep_ros") -> None:
        self.path = Path(path)
        if self.path.exists() and any(self.path.iterdir()):
            raise BagError(f"bag directory {self.path} exists and is not empty; not overwriting")
        self.path.mkdir(parents=True, exist_ok=True)
        self.chunk_size = int(chunk_size)
        self.max_file_bytes = int(max_file_bytes)
        self.max_file_seconds = float(max_file_seconds)
        self.flush_period = float(flush_period)
        self.compression = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                            "none": CompressionType.NONE}[compression]
        self.library = library
        self.topics: dict[str, Topic] = {}
        self.files: list[FileInfo] = []
        self.current: _File | None = None
        self.last_flush = time.monotonic()
        self.count = 0
        self.closed = False
        self._open_file()

    # --------------------------------------------------------------------------- files
    def _open_file(self) -> None:
        index = len(self.files)
        final = self.path / f"{self.path.name}_{index}.mcap"
        active = final.with_name(final.name + ACTIVE)
        stream = open(active, "xb")  # Writer.flush() pushes it to the OS: flushed chunks survive SIGKILL
        w = Writer(stream, chunk_size=self.chunk_size, compression=self.compression)
        w.start(profile="ros2", library=self.library)
        self.current = _File(final, w, stream, time.monotonic())
        self._schemas: dict[str, int] = {}
        for t in self.topics.values():
            self._register(t)
        self.current.writer.flush()

    def _register(self, t: Topic) -> None:
        assert self.current is not None
        w = self.current.writer
        sid = self._schemas.get(t.msgtype)
        if sid is None:
            sid = w.register_schema(name=t.msgtype, encoding="ros2msg", data=t.msgdef.encode())
            self._schemas[t.msgtype] = sid
        t.channel_id = w.register_channel(topic=t.name, message_encoding="cdr", schema_id=sid,
                                          metadata={"offered_qos_profiles": dump_qos(t.qos),
                                                    "topic_type_hash": t.type_hash})

    def _close_file(self) -> None:
        f = self.current
        if f is None:
            return
        f.writer.finish()
        f.stream.flush()
        os.fsync(f.stream.fileno())
        f.stream.close()
        os.replace(f.path.with_name(f.path.name + ACTIVE), f.path)
        self.files.append(FileInfo(f.path.name, f.count, f.start_ns, f.end_ns))
        self.current = None
        self.write_metadata()

    def rotate(self) -> None:
        """Finish the current file and start the next one."""
        self._close_file()
        self._open_file()

    # --------------------------------------------------------------------------- writing
    def add_topic(self, name: str, msgtype: str, qos: list[dict[str, Any]] | None = None,
                  type_hash_: str = "", msgdef_text: str | None = None) -> Topic:
        """Register ``name`` (idempotent for the same type); ``qos`` = the offered profiles."""
        t = self.topics.get(name)
        if t is not None:
            if t.msgtype != msgtype:
                raise BagError(f"topic {name}: type {msgtype} differs from the recorded {t.msgtype}")
            return t
        # rosbags refuses a bag whose stored type hash differs from the one it computes from the
        # schema; it cannot compute the right one for pkg/srv/* types (it files them under
        # pkg/srv/msg/*). Store the publisher's hash only where rosbags agrees with it, else none
        # (rosbag2 accepts an empty hash).
        text = msgdef_text or msgdef(msgtype)
        computed = type_hash(msgtype, text)
        digest = type_hash_ if type_hash_ and type_hash_ == computed else ""
        t = Topic(name, msgtype, list(qos or [qos_dict()]), text, digest)
        self.topics[name] = t
        self._register(t)
        return t

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Write one serialized (CDR) message on a registered topic."""
        t = self.topics.get(topic)
        if t is None:
            raise BagError(f"topic {topic} was not added to the bag")
        f = self.current
        assert f is not None
        f.writer.add_message(channel_id=t.channel_id, log_time=stamp_ns, publish_time=stamp_ns, data=data,
                             sequence=t.count)
        t.count += 1
        f.count += 1
        self.count += 1
        if not f.start_ns or stamp_ns < f.start_ns:
            f.start_ns = stamp_ns
        f.end_ns = max(f.end_ns, stamp_ns)
        if f.stream.tell() >= self.max_file_bytes:
            self.rotate()

    def tick(self) -> None:
        """Call periodically: flush the open chunk every ``flush_period`` s; rotate by time."""
        now = time.monotonic()
        f = self.current
        if f is None:
            return
        if now - self.last_flush >= self.flush_period:
            f.writer.flush()
            self.last_flush = now
        if now - f.opened >= self.max_file_seconds and f.count:
            self.rotate()

    def close(self) -> None:
        """Finish the open file, rename it, write ``metadata.yaml``."""
        if self.closed:
            return
        self._close_file()
        self.closed = True

    # --------------------------------------------------------------------------- metadata
    def write_metadata(self) -> None:
        """(Re)write ``metadata.yaml`` for the finished files (atomic rename)."""
        write_metadata(self.path, self.files, list(self.topics.values()))


def write_metadata(path: Path, files: list[FileInfo], topics: list[Topic]) -> None:
    """Write a rosbag2 v9 ``metadata.yaml`` describing ``files`` and ``topics``."""
    starts = [f.start_ns for f in files if f.count]
    ends = [f.end_ns for f in files if f.count]
    start = min(starts) if starts else 0
    end = max(ends) if ends else 0
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos, "type_description_hash": t.type_hash},
             "message_count": t.count}
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [{"path": f.path, "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                   "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)}, "message_count": f.count}
                  for f in files],
        "custom_data": {"writer": "mep_ros"},
        "ros_distro": "jazzy",
    }
    tmp = path / "metadata.yaml.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        yaml.safe_dump({"rosbag2_bagfile_information": info}, fh, default_flow_style=False, sort_keys=False)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path / "metadata.yaml")
