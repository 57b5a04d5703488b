"""Reading mep bags with rosbags (an independent reader): messages, mep payloads, the world."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Iterator

from rosbags.highlevel import AnyReader

from mep_msgs_py.messages import Message, decode
from mep_ros.core.errors import BagError, MessageError

from .types import STRING, typestore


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
        raise BagError(f"{p}: no metadata.yaml and no finished .mcap file"
                       + (f" (found {len(active)} unfinished .mcap.active: run 'mep bag recover {p}')" if active else ""))
    if p.is_file() and p.suffix == ".mcap":
        return [p]
    if p.is_file() and p.name.endswith(".mcap.active"):
        raise BagError(f"{p}: an unfinished file; run 'mep bag recover {p}'")
    raise BagError(f"{p}: not a bag directory or .mcap file")


class Bag:
    """A read-only view of a bag: connections and messages (raw or decoded)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        paths = bag_paths(path)
        try:
            self.reader = AnyReader(paths, default_typestore=typestore())
            self.reader.open()
        except BagError:
            raise
        except Exception as e:  # noqa: BLE001 - rosbags raises many types
            raise BagError(f"{path}: cannot open: {type(e).__name__}: {e} (try 'mep bag recover')") from e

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
        return typestore().deserialize_cdr(raw, msgtype)

    def mep(self, topic_suffix: str, expected: type[Message] | None = None) -> Iterator[tuple[int, Message]]:
        """Decoded mep messages of the String topics ending in ``topic_suffix``; malformed ones are skipped."""
        topics = [c.topic for c in self.reader.connections if c.topic.endswith("/" + topic_suffix)
                  and c.msgtype == STRING]
        for _topic, _type, t, raw in self.messages(topics):
            try:
                yield t, decode(self.deserialize(raw, STRING).data, expected)
            except MessageError:
                continue

    def duration_ns(self) -> int:
        return int(self.reader.duration)

    def message_count(self) -> int:
        return int(self.reader.message_count)
