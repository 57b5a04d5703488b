"""Recorder crash with rotation (real processes): kill -9 mid-run; every rotated file is complete,
only the open one is damaged, and ``mep bag recover`` salvages >= 95 % into a bag rosbags opens.
(The plain kill -9 + recover case is test/system/test_system.py::test_recorder_kill9_then_recover.)"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest

from mep_msgs_py import names

from .conftest import wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]


def transitions_in(path) -> int:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    chans = {cid: c.topic for cid, c in summary.channels.items()}
    return sum(n for cid, n in summary.statistics.channel_message_counts.items()
               if chans[cid].endswith("world/transitions"))


def test_recorder_kill9_with_rotation_bounded_loss(procs, tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / "bag"
    procs.start("recorder", bag_path=str(bag), max_file_mb=0.03, max_file_seconds=1.0)
    procs.start("world_sim", world="mining", seed=1)
    c = procs.caller()
    assert c.wait_for(names.WORLD_DESCRIBE, 30)
    from std_msgs.msg import String

    from mep_msgs_py.qos import LATCHED
    status: list[str] = []
    c.node.create_subscription(String, "recorder/status", lambda m: status.append(m.data), LATCHED)
    wait_until(lambda: (c.spin(0.1), any("world/transitions" in s for s in status))[1], 30, 0.0,
               "recorder subscribed to world/transitions")
    c.spin(0.5)
    sent = 0
    t_end = time.monotonic() + 4.0
    while time.monotonic() < t_end:
        assert c.call(names.world_act("get_wood" if sent % 2 else "get_stone"), timeout=10).success
        sent += 1
    rate = sent / 4.0
    time.sleep(0.6)  # > flush_period (0.25 s)
    procs.kill9("recorder")
    finished = sorted(bag.glob("*.mcap"))
    active = sorted(bag.glob("*.mcap.active"))
    assert len(finished) >= 2 and len(active) == 1, (finished, active)  # rotated by size/time
    in_finished = sum(transitions_in(f) for f in finished)  # complete files: summary and all
    # only the open file can lose anything, and it holds at most ~max_file_seconds of data
    assert sent - in_finished <= rate * 1.5 + 50, (sent, in_finished, rate)
    code = "import sys; from mep_ros.cli import main; sys.exit(main(sys.argv[1:]))"
    p = subprocess.run([sys.executable, "-c", code, "bag", "recover", str(bag), "--out", str(tmp_path / "rec")],
                       capture_output=True, text=True, timeout=120, env=procs.env)
    assert p.returncode == 0, p.stdout + p.stderr
    ts = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([tmp_path / "rec"], default_typestore=ts) as r:
        n = sum(c.msgcount for c in r.connections if c.topic.endswith("world/transitions"))
        seqs = sorted(json.loads(r.deserialize(raw, con.msgtype).data)["seq"]
                      for con, _t, raw in r.messages(connections=[x for x in r.connections
                                                                  if x.topic.endswith("world/transitions")]))
    assert n >= 0.95 * sent, (n, sent)
    assert len(set(seqs)) == len(seqs)  # no duplicates from overlapping files
    print(f"recorder kill -9 with rotation: sent {sent}, in {len(finished)} finished files {in_finished}, "
          f"recovered {n} ({n / sent:.1%})")
