"""Recorder crash with rotation (a real recorder process, typed transitions from the test): kill -9
mid-run; every rotated file is complete, only the open one is damaged, and ``mep bag recover``
salvages >= 95 % into a typed bag."""

from __future__ import annotations

import os
import signal
import subprocess
import time
import uuid

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]
rclpy = pytest.importorskip("rclpy")

from ..conftest import domain_id, wait_until  # noqa: E402
from ..kit.bags import recorder_cmd  # noqa: E402
from ..kit.procs import MEP, Proc  # noqa: E402


def transitions_in(path) -> int:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    chans = {cid: c.topic for cid, c in summary.channels.items()}
    return sum(
        n
        for cid, n in summary.statistics.channel_message_counts.items()
        if chans[cid].endswith("world/transitions")
    )


@pytest.fixture
def recorder(tmp_path):
    """``recorder(env, ns, **params)`` starts a recorder process; any still running is killed (-9)
    at the end."""
    started: list[Proc] = []

    def start(env: dict[str, str], ns: str, **params) -> subprocess.Popen:
        started.append(Proc(recorder_cmd(ns, **params), env, tmp_path / "recorder.log"))
        return started[-1].p

    yield start
    for p in started:
        if p.p.poll() is None:
            p.p.kill()
            p.p.wait(10)


def test_recorder_kill9_with_rotation_bounded_loss(recorder, tmp_path):
    from rclpy.executors import SingleThreadedExecutor

    from mep_msgs.msg import RecorderStatus, Transition
    from mep_msgs_py.qos import LATCHED, LOSSLESS
    from mep_ros.bag.reader import Bag
    from mep_ros.bag.recover import scan
    from mep_ros.core.port import WorldInterface
    from mep_ros.core.world_file import load_world
    from mep_ros.ros.world.messages import transition_msg

    domain = domain_id()
    ns = f"/rec{uuid.uuid4().hex[:8]}"
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
    )
    bag = tmp_path / "bag"
    rec = recorder(
        env,
        ns,
        bag_path=str(bag),
        allowed_dirs=str(tmp_path),
        max_file_mb=0.03,
        max_file_seconds=1.0,
    )
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("rec_test", context=ctx, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        pub = node.create_publisher(Transition, f"{ns}/world/transitions", LOSSLESS)
        status: list = []
        node.create_subscription(RecorderStatus, f"{ns}/recorder/status", status.append, LATCHED)
        topic = f"{ns}/world/transitions"
        wait_until(
            lambda: (
                ex.spin_once(timeout_sec=0.05),
                status and topic in status[-1].topics and node.count_subscribers(topic) >= 1,
            )[1],
            60,
            "recorder subscribed to world/transitions",
            step=0.0,
        )
        iface = WorldInterface.of(load_world("mining"))
        sent = 0
        t_end = time.monotonic() + 4.0
        while time.monotonic() < t_end:
            for _ in range(50):
                sent += 1
                pub.publish(
                    transition_msg(
                        iface, "s", sent, sent % iface.n_actions, sent % 7, sent % 11, 0, sent
                    )
                )
            ex.spin_once(timeout_sec=0.05)
        rate = sent / 4.0
        # what the recorder received is flushed to the OS (at least flush_period apart): then kill
        # it
        wait_until(
            lambda: (ex.spin_once(timeout_sec=0.05), scan(bag).get(topic, 0) >= 0.97 * sent)[1],
            60,
            "the recorder flushed what it received",
            step=0.0,
        )
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(10)
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    finished = sorted(bag.glob("*.mcap"))
    active = sorted(bag.glob("*.mcap.active"))
    assert len(finished) >= 2 and len(active) == 1, (finished, active)  # rotated by size/time
    in_finished = sum(transitions_in(f) for f in finished)  # complete files: summary and all
    # only the open file can lose anything, and it holds at most ~max_file_seconds of data
    assert sent - in_finished <= rate * 1.5 + 50, (sent, in_finished, rate)
    p = subprocess.run(
        [*MEP, "bag", "recover", str(bag), "--out", str(tmp_path / "rec")],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    with Bag(tmp_path / "rec") as b:
        seqs = [int(m.seq) for _t, m in b.mep("world/transitions")]
        assert b.connections[0].msgtype == "mep_msgs/msg/Transition"
    assert len(seqs) >= 0.95 * sent, (len(seqs), sent)
    assert len(set(seqs)) == len(seqs)  # no duplicates from overlapping files
    print(
        f"recorder kill -9 with rotation: sent {sent}, in {len(finished)} finished files "
        f"{in_finished}, "
        f"recovered {len(seqs)} ({len(seqs) / sent:.1%})"
    )
