"""Reading mep bags with rosbags (an independent reader): connections, raw and decoded typed messages.

Messages are decoded with a typestore built from the Jazzy standard types plus the bag's own
``ros2msg`` schemas (see :mod:`mep_ros.bag.types`), so any recorded type decodes without the
interface package installed. Bags of the old format (JSON text in ``std_msgs/msg/String`` on the
mep topics) are refused with a :class:`~mep_ros.core.errors.BagError` naming that format.
Imports no rclpy.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterator

from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat

from mep_ros.core.errors import BagError

from .types import MEP_TOPICS, jazzy, register_schema, suffix_of

STRING = "std_msgs/msg/String"

OLD_FORMAT = "mep JSON-in-std_msgs/msg/String format (mep_ros before the typed mep_msgs interfaces)"


def bag_paths(path: str | os.PathLike[str]) -> list[Path]:
    """What to give AnyReader: a bag directory with metadata.yaml, or a single .mcap file."""
    p = Path(path)
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return [p]
        files = sorted(p.glob("*.mcap"))
        if files:
            return files
        active = sorted(p.glob("*.mcap.active"))
        hint = f" (found {len(active)} unfinished .mcap.active: run 'mep bag recover {p}')" if active else ""
        raise BagError(f"{p}: no metadata.yaml and no finished .mcap file{hint}")
    if p.is_file() and p.suffix == ".mcap":
        return [p]
    if p.is_file() and p.name.endswith(".mcap.active"):
        raise BagError(f"{p}: an unfinished file; run 'mep bag recover {p}'")
    raise BagError(f"{p}: not a bag directory or .mcap file")


def typestore_of(connections: list[Any]) -> Any:
    """A rosbags typestore: Jazzy's standard types plus every ``ros2msg`` schema of ``connections``."""
    ts = jazzy()
    done: set[str] = set()
    for c in connections:
        if c.msgtype in done or c.msgdef.format != MessageDefinitionFormat.MSG or not c.msgdef.data:
            continue
        register_schema(ts, c.msgdef.data, c.msgtype)
        done.add(c.msgtype)
    return ts


class Bag:
    """A read-only view of a bag: connections, raw messages and messages decoded to structured objects."""

    def __init__(self, path: str | os.PathLike[str], *, allow_old: bool = False) -> None:
        self.path = Path(path)
        paths = bag_paths(path)
        try:
            self.reader = AnyReader(paths, default_typestore=jazzy())
            self.reader.open()
        except BagError:
            raise
        except Exception as e:  # noqa: BLE001 - rosbags raises many types
            raise BagError(f"{path}: cannot open: {type(e).__name__}: {e} (try 'mep bag recover')") from e
        try:
            if not allow_old:
                old = sorted(c.topic for c in self.reader.connections
                             if c.msgtype == STRING and suffix_of(c.topic) is not None)
                if old:
                    raise BagError(f"{path}: recorded in the old {OLD_FORMAT}: {', '.join(old[:3])} carry "
                                   f"{STRING}; this mep_ros reads typed bags only (re-record the run, or read the "
                                   "bag with an mep_ros release from before the typed interfaces)")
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
        """One message decoded with the bag's typestore (a rosbags dataclass with the message's fields)."""
        try:
            return self.typestore.deserialize_cdr(raw, msgtype)
        except Exception as e:  # noqa: BLE001 - KeyError for an unknown type, SerdeError, ...
            raise BagError(f"{self.path}: cannot decode a {msgtype}: {type(e).__name__}: {e}") from e

    def decoded(self, topics: list[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """``(topic, timestamp_ns, message)`` of ``topics`` (default: all), decoded, in time order."""
        for topic, msgtype, t, raw in self.messages(topics):
            yield topic, t, self.deserialize(raw, msgtype)

    def mep(self, rel: str) -> Iterator[tuple[int, Any]]:
        """``(timestamp_ns, message)`` of the typed mep topics ending in ``rel`` (e.g. ``world/transitions``)."""
        want = MEP_TOPICS.get(rel)
        topics = [c.topic for c in self.reader.connections
                  if suffix_of(c.topic) == rel and (want is None or c.msgtype == want)]
        for _topic, t, msg in self.decoded(topics) if topics else ():
            yield t, msg

    def duration_ns(self) -> int:
        return int(self.reader.duration)

    def message_count(self) -> int:
        return int(self.reader.message_count)
