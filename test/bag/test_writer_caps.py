"""The bag writer's bounds: oversized messages refused and counted, a total size cap and a
file-count cap that stop the bag (later messages counted as dropped), the bag readable
afterwards."""

from __future__ import annotations

import os

import pytest

pytest.importorskip("rclpy")


def _transition(i: int, text_bytes: int = 0):
    from mep_msgs.msg import Transition

    return Transition(
        seq=i,
        session="s1" + os.urandom(text_bytes // 2).hex(),
        world="mining",
        action="get_wood",
        action_index=0,
        before=[False] * 22,
        after=[True] + [False] * 21,
    )


def _writer(path, **caps):
    from mep_ros.bag.writer import BagWriter

    w = BagWriter(path, max_file_bytes=64 * 1024, chunk_size=4096, **caps)
    w.add_topic("/mep/world/transitions", "mep_msgs/msg/Transition")
    return w


def _count(path) -> int:
    from mep_ros.bag.reader import Bag

    with Bag(path) as b:
        return sum(t["count"] for t in b.topics().values())


def test_oversized_messages_are_refused_and_counted(tmp_path):
    from rclpy.serialization import serialize_message

    w = _writer(tmp_path / "b", max_message_bytes=4096)
    assert w.write("/mep/world/transitions", 1, serialize_message(_transition(0)))
    assert not w.write("/mep/world/transitions", 2, serialize_message(_transition(1, 2**20)))
    assert w.write("/mep/world/transitions", 3, serialize_message(_transition(2)))
    w.close()
    assert (w.count, w.oversized, w.dropped, w.stopped) == (2, 1, 0, "")
    assert _count(tmp_path / "b") == 2
    assert sum(p.stat().st_size for p in (tmp_path / "b").iterdir()) < 64 * 1024


def test_total_size_cap_stops_the_bag_and_counts_what_is_dropped(tmp_path):
    from rclpy.serialization import serialize_message

    cap = 300 * 1024
    w = _writer(tmp_path / "b", max_total_bytes=cap)
    ok = sum(
        w.write("/mep/world/transitions", i + 1, serialize_message(_transition(i, 8000)))
        for i in range(200)
    )
    w.close()
    size = sum(p.stat().st_size for p in (tmp_path / "b").iterdir() if p.suffix == ".mcap")
    assert w.stopped.startswith("max_total_bytes") and w.dropped == 200 - ok and 0 < ok < 200, (
        w.stopped,
        ok,
    )
    assert size <= cap, size
    assert _count(tmp_path / "b") == ok == w.count  # every message written is readable, none half


def test_file_count_cap_stops_after_that_many_files(tmp_path):
    from rclpy.serialization import serialize_message

    w = _writer(tmp_path / "b", max_files=2)
    ok = sum(
        w.write("/mep/world/transitions", i + 1, serialize_message(_transition(i, 8000)))
        for i in range(200)
    )
    w.close()
    assert len(w.files) == 2 and w.stopped.startswith("max_files") and w.dropped == 200 - ok > 0, (
        w.files,
        w.stopped,
    )
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == [
        "b_0.mcap",
        "b_1.mcap",
        "metadata.yaml",
    ]
    assert _count(tmp_path / "b") == ok
