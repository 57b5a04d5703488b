"""Salvage what a crashed writer left: stream-read every MCAP file of a bag up to the damage.

Only a streaming reader gets anything out of a file without its footer (docs/bags.md): the
seeking readers and rosbags refuse it. :func:`recover` reads each ``.mcap`` /
``.mcap.active`` file record by record with ``mcap.stream_reader.StreamReader`` (chunks are
decompressed as they come) until the first error, and writes the messages, with their
channels' schemas and ``offered_qos_profiles``, into a new, finished bag that rosbags opens.
Each message is decoded against its channel's schema first: one that does not decode (a length field
saying 2^31, a cut message) is left out and counted with its topic and index
(:attr:`FileReport.undecodable`), so the recovered bag reads whole. Only regular files are read
(a FIFO named ``x.mcap`` would block forever).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import yaml
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from mep_ros.core.errors import BagError

from .reader import regular_file, shown
from .typestore import jazzy, register_schema
from .writer import ACTIVE, BagWriter, qos_dict

#: undecodable messages listed per file (the rest only counted)
MAX_LISTED = 20


class _Decoder:
    """Decodes a message of a channel against its schema (a typestore per schema); None if it
    can."""

    def __init__(self) -> None:
        self.stores: dict[int, tuple[Any, str] | None] = {}

    def error(self, schema: Schema | None, raw: bytes) -> str | None:
        if schema is None or schema.encoding != "ros2msg":
            return None  # nothing to decode it by: kept as it is
        if schema.id not in self.stores:
            try:
                ts = jazzy()
                register_schema(ts, schema.data.decode("utf-8", "replace"), schema.name)
                self.stores[schema.id] = (ts, schema.name)
            except Exception:  # a schema rosbags cannot read: its messages are kept unjudged
                self.stores[schema.id] = None
        store = self.stores[schema.id]
        if store is None:
            return None
        try:
            store[0].deserialize_cdr(raw, store[1])
        except Exception as e:  # SerdeError, IndexError, struct.error, ...
            return f"{type(e).__name__}: {str(e)[:120]}"
        return None


@dataclass
class FileReport:
    """What one file gave."""

    path: str
    messages: int = 0
    complete: bool = True
    error: str = ""
    undecodable: int = 0
    skipped: list[tuple[str, int, str]] = field(
        default_factory=list
    )  # (topic, index in topic, why), the first few


@dataclass
class RecoverReport:
    """What :func:`recover` did."""

    out: str
    files: list[FileReport] = field(default_factory=list)

    @property
    def messages(self) -> int:
        return sum(f.messages for f in self.files)

    @property
    def undecodable(self) -> int:
        return sum(f.undecodable for f in self.files)


def _files(src: Path) -> list[Path]:
    try:
        return _listed(src)
    except OSError as e:  # a name too long, no permission: one line, the path clipped
        raise BagError(f"{shown(src)}: {e.strerror or e}") from None


def _listed(src: Path) -> list[Path]:
    if src.exists() and not src.is_dir():
        return [regular_file(src)]
    if not src.is_dir():
        raise BagError(f"{shown(src)}: no such bag directory or file")
    files = [
        p for p in src.iterdir() if p.name.endswith(".mcap") or p.name.endswith(".mcap" + ACTIVE)
    ]
    for p in files:
        regular_file(p)

    def index(p: Path) -> tuple[int, str]:
        stem = p.name.split(".mcap")[0]
        tail = stem.rsplit("_", 1)[-1]
        return (int(tail) if tail.isdigit() else 0, p.name)

    if not files:
        raise BagError(f"{shown(src)}: no .mcap or .mcap.active files")
    return sorted(files, key=index)


def _qos(channel: Channel) -> list[dict[str, Any]]:
    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        q = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        q = None
    if isinstance(q, list) and all(isinstance(x, dict) for x in q) and q:
        return q
    return [qos_dict()]


def _records(path: Path) -> Iterator[Any]:
    """The records of MCAP file ``path``, stream-read (chunks decompressed as they come); raises
    where the file is damaged or ends."""
    with open(path, "rb") as fh:
        yield from StreamReader(fh, skip_magic=False, record_size_limit=256 * 2**20).records


def recover(
    src: str | os.PathLike[str], out: str | os.PathLike[str] | None = None
) -> RecoverReport:
    """Rewrite every readable message of bag ``src`` into the new bag ``out`` (default
    ``<src>_recovered``)."""
    src = Path(src)
    files = _files(src)
    dst = Path(out) if out else src.with_name(src.name.split(".mcap")[0] + "_recovered")
    writer = BagWriter(dst)
    report = RecoverReport(str(dst))
    try:
        for path in files:
            fr = FileReport(str(path))
            report.files.append(fr)
            schemas: dict[int, Schema] = {}
            channels: dict[int, Channel] = {}
            decoder = _Decoder()
            index: dict[str, int] = {}
            try:
                for rec in _records(path):
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        ch = channels.get(rec.channel_id)
                        if ch is None:
                            continue
                        i = index[ch.topic] = index.get(ch.topic, -1) + 1
                        why = decoder.error(schemas.get(ch.schema_id), rec.data)
                        if why is not None:
                            fr.undecodable += 1
                            if len(fr.skipped) < MAX_LISTED:
                                fr.skipped.append((ch.topic, i, why))
                            continue
                        if ch.topic not in writer.topics:
                            sc = schemas.get(ch.schema_id)
                            msgtype = sc.name if sc else "std_msgs/msg/String"
                            text = sc.data.decode("utf-8", "replace") if sc else None
                            writer.add_topic(
                                ch.topic,
                                msgtype,
                                _qos(ch),
                                ch.metadata.get("topic_type_hash", ""),
                                msgdef_text=text,
                            )
                        writer.write(ch.topic, rec.log_time, rec.data)
                        fr.messages += 1
            except Exception as e:  # truncated data raises EndOfFile, struct.error, ...
                fr.complete = False
                fr.error = f"{type(e).__name__}: {e}"[:200]
    finally:
        writer.close()
    return report


def scan(src: str | os.PathLike[str]) -> dict[str, int]:
    """Messages per topic readable now in bag ``src``, the file being written included (stream-read
    up to the last flushed chunk); for watching a live recording. Never raises on a damaged or
    growing file."""
    counts: dict[str, int] = {}
    try:
        files = _files(Path(src))
    except BagError:
        return counts
    for path in files:
        channels: dict[int, str] = {}
        try:
            for rec in _records(path):
                if isinstance(rec, Channel):
                    channels[rec.id] = rec.topic
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    t = channels[rec.channel_id]
                    counts[t] = counts.get(t, 0) + 1
        except Exception:  # the end of a growing file is not a record yet
            continue
    return counts
