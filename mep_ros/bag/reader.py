"""Reading mep bags with rosbags (an independent reader): connections, raw and decoded typed
messages.

Messages are decoded with a typestore built from the Jazzy standard types plus the bag's own
``ros2msg`` schemas (see :mod:`mep_ros.bag.types`), so any recorded type decodes without the
interface package installed. Bags of the old format (JSON text in ``std_msgs/msg/String`` on the
mep topics) are refused with a :class:`~mep_ros.core.errors.BagError` naming that format.
Imports no rclpy.
"""

from __future__ import annotations

import os
import stat
from collections import Counter
from pathlib import Path
from typing import Any, Iterator

from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat

from mep_ros.core.errors import BagError
from mep_ros.core.safe_files import kind

from .types import MEP_TOPICS, suffix_of
from .typestore import jazzy, register_schema

STRING = "std_msgs/msg/String"

OLD_FORMAT = "mep JSON-in-std_msgs/msg/String format (mep_ros before the typed mep_msgs interfaces)"


def regular_file(p: Path) -> Path:
    """``p`` if it is a regular file (not followed if a symlink to one is fine); else a one-line
    BagError.

    A FIFO named ``x.mcap`` would block the reader's open() forever, a device would be read without
    end.
    """
    try:
        st = p.stat()
    except OSError as e:
        raise BagError(f"{shown(p)}: cannot read: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        raise BagError(
            f"{shown(p)}: not a regular file ({kind(st.st_mode)}); a bag holds regular files only"
        )
    return p


def bag_paths(path: str | os.PathLike[str]) -> list[Path]:
    """What to give AnyReader: a bag directory with metadata.yaml, or a single .mcap file (regular
    files only)."""
    try:
        return _bag_paths(Path(path))
    except (
        OSError
    ) as e:  # a name too long, a loop of symlinks, no permission: one line, the path clipped
        raise BagError(f"{shown(path)}: {e.strerror or e}") from None


def shown(path: str | os.PathLike[str]) -> str:
    """A path as an error shows it (at most 200 characters)."""
    text = os.fspath(path)
    return text if len(text) <= 200 else text[:197] + "..."


def _bag_paths(p: Path) -> list[Path]:
    if p.is_dir():
        meta = p / "metadata.yaml"
        if meta.exists() or meta.is_symlink():
            regular_file(meta)
            for f in p.iterdir():  # every file the metadata may name
                if f.name.endswith((".mcap", ".db3")):
                    regular_file(f)
            return [p]
        files = sorted(p.glob("*.mcap"))
        if files:
            return [regular_file(f) for f in files]
        active = sorted(p.glob("*.mcap.active"))
        hint = (
            f" (found {len(active)} unfinished .mcap.active: run 'mep bag recover {p}')"
            if active
            else ""
        )
        raise BagError(f"{shown(p)}: no metadata.yaml and no finished .mcap file{hint}")
    if p.name.endswith(".mcap.active") and p.exists():
        regular_file(p)
        raise BagError(f"{shown(p)}: an unfinished file; run 'mep bag recover {shown(p)}'")
    if p.suffix == ".mcap" and p.exists():
        return [regular_file(p)]
    raise BagError(f"{shown(p)}: not a bag directory or .mcap file")


def typestore_of(connections: list[Any]) -> Any:
    """A rosbags typestore: Jazzy's standard types plus every ``ros2msg`` schema of
    ``connections``."""
    ts = jazzy()
    done: set[str] = set()
    for c in connections:
        if c.msgtype in done or c.msgdef.format != MessageDefinitionFormat.MSG or not c.msgdef.data:
            continue
        register_schema(ts, c.msgdef.data, c.msgtype)
        done.add(c.msgtype)
    return ts


#: undecodable messages listed one by one (the rest only counted)
MAX_SKIPPED_SHOWN = 20


class Bag:
    """A read-only view of a bag: connections, raw messages and messages decoded to structured
    objects."""

    def __init__(self, path: str | os.PathLike[str], *, allow_old: bool = False) -> None:
        self.path = Path(path)
        self.undecodable: Counter[str] = Counter()  # topic -> messages that did not decode
        self.skipped: list[dict[str, Any]] = []
        self._skipped_keys: set[tuple[str, int]] = set()
        paths = bag_paths(path)
        try:
            self.reader = AnyReader(paths, default_typestore=jazzy())
            self.reader.open()
        except BagError:
            raise
        except Exception as e:  # rosbags raises many types
            raise BagError(
                f"{path}: cannot open: {type(e).__name__}: {str(e)[:200]} (try 'mep bag recover')"
            ) from e
        try:
            if not allow_old:
                old = sorted(
                    c.topic
                    for c in self.reader.connections
                    if c.msgtype == STRING and suffix_of(c.topic) is not None
                )
                if old:
                    raise BagError(
                        f"{path}: recorded in the old {OLD_FORMAT}: {', '.join(old[:3])} carry "
                        f"{STRING}; this mep_ros reads typed bags only (re-record the run, or "
                        f"read the "
                        "bag with an mep_ros release from before the typed interfaces)"
                    )
            self.typestore = typestore_of(list(self.reader.connections))
        except BaseException:
            self.reader.close()
            raise

    def close(self) -> None:
        self.reader.close()

    def __enter__(self) -> "Bag":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def connections(self) -> list[Any]:
        return list(self.reader.connections)

    def topics(self) -> dict[str, dict[str, Any]]:
        """Per topic: type, message count and offered QoS durability."""
        out: dict[str, dict[str, Any]] = {}
        for c in self.reader.connections:
            d = out.setdefault(c.topic, {"type": c.msgtype, "count": 0, "durability": set()})
            d["count"] += c.msgcount
            for q in getattr(c.ext, "offered_qos_profiles", []) or []:
                d["durability"].add(q.durability.name.lower())
        return out

    def messages(self, topics: list[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
        """``(topic, msgtype, timestamp_ns, raw_cdr)`` in time order."""
        conns = [c for c in self.reader.connections if topics is None or c.topic in topics]
        if not conns:
            return
        for c, t, raw in self.reader.messages(connections=conns):
            yield c.topic, c.msgtype, t, raw

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        """One message decoded with the bag's typestore (a rosbags dataclass with the message's
        fields)."""
        try:
            return self.typestore.deserialize_cdr(raw, msgtype)
        except Exception as e:  # KeyError for an unknown type, SerdeError, ...
            raise BagError(
                f"{self.path}: cannot decode a {msgtype}: {type(e).__name__}: {str(e)[:200]}"
            ) from e

    def decoded(
        self, topics: list[str] | None = None, raw: bool = False
    ) -> Iterator[tuple[str, int, Any]]:
        """``(topic, timestamp_ns, message)`` of ``topics`` (default: all), decoded one by one, in
        time order (with ``raw``: ``(topic, timestamp_ns, (message, cdr_bytes))``).

        A message that does not decode is skipped and counted in :attr:`undecodable` with where it
        is (:attr:`skipped`: topic, its index among that topic's messages, its time and why); one
        bad message never spoils the rest of the bag.
        """
        index: Counter[str] = Counter()
        for topic, msgtype, t, data in self.messages(topics):
            i = index[topic]
            index[topic] += 1
            try:
                msg = self.typestore.deserialize_cdr(data, msgtype)
            except Exception as e:  # SerdeError, IndexError, struct.error, ...: one message
                self._skip(topic, i, t, len(data), f"{type(e).__name__}: {str(e)[:120]}")
                continue
            yield topic, t, ((msg, data) if raw else msg)

    def _skip(self, topic: str, index: int, t: int, size: int, why: str) -> None:
        key = (topic, index)
        if key in self._skipped_keys:  # the same message read again (a second pass over the topic)
            return
        self._skipped_keys.add(key)
        self.undecodable[topic] += 1
        if len(self.skipped) < MAX_SKIPPED_SHOWN:
            self.skipped.append(
                {"topic": topic, "index": index, "time_ns": int(t), "bytes": size, "error": why}
            )

    def mep(self, rel: str, raw: bool = False) -> Iterator[tuple[int, Any]]:
        """``(timestamp_ns, message)`` of the typed mep topics ending in ``rel`` (e.g.
        ``world/transitions``); with ``raw``, ``(timestamp_ns, (message, cdr_bytes))``. Undecodable
        ones are skipped (:meth:`decoded`)."""
        want = MEP_TOPICS.get(rel)
        topics = [
            c.topic
            for c in self.reader.connections
            if suffix_of(c.topic) == rel and (want is None or c.msgtype == want)
        ]
        for _topic, t, msg in self.decoded(topics, raw) if topics else ():
            yield t, msg

    def skips(self) -> dict[str, Any]:
        """What did not decode so far: the count per topic and the first :data:`MAX_SKIPPED_SHOWN`
        (topic, index)."""
        return {
            "undecodable": sum(self.undecodable.values()),
            "per_topic": dict(sorted(self.undecodable.items())),
            "first": list(self.skipped),
        }

    def duration_ns(self) -> int:
        return int(self.reader.duration)

    def message_count(self) -> int:
        return int(self.reader.message_count)
