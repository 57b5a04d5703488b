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

Bounds (each 0 = none): a message longer than ``max_message_bytes`` is refused and counted in
:attr:`BagWriter.oversized` before anything is written; when the bag would pass ``max_total_bytes``
(all its files together) or would need more than ``max_files`` files, the open file is finished, the
bag stops growing (:attr:`BagWriter.stopped` says why) and every later message is counted in
:attr:`BagWriter.dropped`, never written. The bag on disk stays readable either way.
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
from mep_ros.core.safe_files import atomic_write_at

from .types import msgdef, type_hash

INFINITE = {"sec": 9223372036, "nsec": 854775807}
ZERO = {"sec": 0, "nsec": 0}
ACTIVE = ".active"
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)


def qos_dict(
    history: str = "keep_last",
    depth: int = 10,
    reliability: str = "reliable",
    durability: str = "volatile",
) -> dict[str, Any]:
    """One rosbag2 (metadata v9) QoS profile; every key present (rosbag2's decoder requires them
    all)."""
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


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

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = 32 * 1024,
        max_file_bytes: int = 64 * 1024 * 1024,
        max_file_seconds: float = 300.0,
        flush_period: float = 0.25,
        compression: str = "zstd",
        library: str = "mep_ros",
        dir_fd: int | None = None,
        max_message_bytes: int = 0,
        max_total_bytes: int = 0,
        max_files: int = 0,
    ) -> None:
        """``dir_fd``: the bag directory already opened (e.g. by
        :func:`mep_ros.ros.process.paths.open_folder`; the writer owns it then): every file is
        created and renamed relative to it, never by path."""
        self.path = Path(path)
        if dir_fd is None:
            try:
                self.path.mkdir(parents=True, exist_ok=True)
                dir_fd = os.open(self.path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
            except OSError as e:
                raise BagError(f"bag directory {self.path}: {e.strerror or e}") from None
        self.dir_fd = dir_fd
        if os.listdir(self.dir_fd):
            os.close(self.dir_fd)
            raise BagError(f"bag directory {self.path} exists and is not empty; not overwriting")
        self.chunk_size = int(chunk_size)
        self.max_file_bytes = int(max_file_bytes)
        self.max_file_seconds = float(max_file_seconds)
        self.flush_period = float(flush_period)
        self.compression = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }[compression]
        self.library = library
        self.max_message_bytes, self.max_total_bytes, self.max_files = (
            int(max_message_bytes),
            int(max_total_bytes),
            int(max_files),
        )
        self.topics: dict[str, Topic] = {}
        self.files: list[FileInfo] = []
        self.current: _File | None = None
        self.last_flush = time.monotonic()
        self.count = 0
        self.closed = False
        self.finished_bytes = 0  # size of the finished files
        self.oversized = 0
        self.dropped = 0
        self.stopped = ""
        self._open_file()

    # --------------------------------------------------------------------------- files
    def _open_file(self) -> None:
        index = len(self.files)
        final = self.path / f"{self.path.name}_{index}.mcap"
        fd = os.open(
            final.name + ACTIVE,
            os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW,
            0o644,
            dir_fd=self.dir_fd,
        )
        stream = os.fdopen(
            fd, "wb"
        )  # Writer.flush() pushes it to the OS: flushed chunks survive SIGKILL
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
        t.channel_id = w.register_channel(
            topic=t.name,
            message_encoding="cdr",
            schema_id=sid,
            metadata={"offered_qos_profiles": dump_qos(t.qos), "topic_type_hash": t.type_hash},
        )

    def _close_file(self) -> None:
        f = self.current
        if f is None:
            return
        f.writer.finish()
        f.stream.flush()
        os.fsync(f.stream.fileno())
        f.stream.close()
        os.replace(
            f.path.name + ACTIVE, f.path.name, src_dir_fd=self.dir_fd, dst_dir_fd=self.dir_fd
        )
        self.finished_bytes += os.stat(f.path.name, dir_fd=self.dir_fd).st_size
        self.files.append(FileInfo(f.path.name, f.count, f.start_ns, f.end_ns))
        self.current = None
        self.write_metadata()

    def rotate(self) -> None:
        """Finish the current file and start the next one (or stop, when ``max_files`` are
        written)."""
        self._close_file()
        if self.max_files and len(self.files) >= self.max_files:
            self._stop(f"max_files: {len(self.files)} file(s) written, the most allowed")
            return
        self._open_file()

    def _stop(self, why: str) -> None:
        """Finish the open file (if any) and write nothing more: later messages are counted in
        ``dropped``."""
        self._close_file()
        self.stopped = why

    def total_bytes(self) -> int:
        """Bytes of the bag's files so far (the open one up to its last write)."""
        return self.finished_bytes + (self.current.stream.tell() if self.current is not None else 0)

    # --------------------------------------------------------------------------- writing
    def add_topic(
        self,
        name: str,
        msgtype: str,
        qos: list[dict[str, Any]] | None = None,
        type_hash_: str = "",
        msgdef_text: str | None = None,
    ) -> Topic:
        """Register ``name`` (idempotent for the same type); ``qos`` = the offered profiles."""
        t = self.topics.get(name)
        if t is not None:
            if t.msgtype != msgtype:
                raise BagError(
                    f"topic {name}: type {msgtype} differs from the recorded {t.msgtype}"
                )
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
        if self.current is not None:  # a stopped bag registers no channel (nothing more is written)
            self._register(t)
        return t

    def write(self, topic: str, stamp_ns: int, data: bytes) -> bool:
        """Write one serialized (CDR) message on a registered topic; False if refused (oversized) or
        dropped (stopped)."""
        t = self.topics.get(topic)
        if t is None:
            raise BagError(f"topic {topic} was not added to the bag")
        if self.max_message_bytes and len(data) > self.max_message_bytes:
            self.oversized += 1
            return False
        if (
            not self.stopped
            and self.max_total_bytes
            and self.total_bytes() + len(data) > self.max_total_bytes
        ):
            self._stop(
                f"max_total_bytes: the bag has {self.total_bytes()} bytes, "
                f"a message of {len(data)} more would pass the {self.max_total_bytes} allowed"
            )
        f = self.current
        if self.stopped or f is None:
            self.dropped += 1
            return False
        f.writer.add_message(
            channel_id=t.channel_id,
            log_time=stamp_ns,
            publish_time=stamp_ns,
            data=data,
            sequence=t.count,
        )
        t.count += 1
        f.count += 1
        self.count += 1
        if not f.start_ns or stamp_ns < f.start_ns:
            f.start_ns = stamp_ns
        f.end_ns = max(f.end_ns, stamp_ns)
        if f.stream.tell() >= self.max_file_bytes:
            self.rotate()
        return True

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
        try:
            self._close_file()
        finally:
            self.closed = True
            os.close(self.dir_fd)

    # --------------------------------------------------------------------------- metadata
    def write_metadata(self) -> None:
        """(Re)write ``metadata.yaml`` for the finished files (atomic rename)."""
        write_metadata(self.path, self.files, list(self.topics.values()), self.dir_fd)


def write_metadata(
    path: Path, files: list[FileInfo], topics: list[Topic], dir_fd: int | None = None
) -> None:
    """Write a rosbag2 v9 ``metadata.yaml`` describing ``files`` and ``topics`` (in ``dir_fd`` if
    given, else ``path``)."""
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
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.msgtype,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": t.qos,
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)},
                "message_count": f.count,
            }
            for f in files
        ],
        "custom_data": {"writer": "mep_ros"},
        "ros_distro": "jazzy",
    }
    own = dir_fd is None
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)) if dir_fd is None else dir_fd
    try:
        text = yaml.safe_dump(
            {"rosbag2_bagfile_information": info}, default_flow_style=False, sort_keys=False
        )
        atomic_write_at(fd, "metadata.yaml", text.encode("utf-8"), 0o644)
    finally:
        if own:
            os.close(fd)
