"""The recorder (a real process) against what a live system does to it: a stranger type on a mep
topic, a recorder that joins late (the world's history replayed) and messages DDS dropped (fetched
from the world's history, written once)."""

from __future__ import annotations

import uuid

import pytest

from ..conftest import domain_id, wait_until
from ..kit.bag_peer import Peer
from ..kit.bags import recorder_cmd, world_session
from ..kit.procs import ros_env

pytestmark = [pytest.mark.ros, pytest.mark.timeout(240)]
rclpy = pytest.importorskip("rclpy")


def test_a_stranger_type_on_a_mep_topic_does_not_take_the_channel(children, tmp_path):
    """A String publisher on world/transitions that appears first: the recorder waits for the typed
    publisher."""
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from mep_msgs.msg import RecorderStatus, State, Transition
    from mep_msgs_py.qos import LATCHED, LOSSLESS
    from mep_ros.bag.reader import Bag
    from mep_ros.bag.recover import scan

    domain = domain_id()
    ns = f"/s{uuid.uuid4().hex[:8]}"
    bag = tmp_path / "bag"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("stranger", context=ctx, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ctx2 = (
        rclpy.Context()
    )  # another participant: one participant cannot offer two types on one topic
    rclpy.init(context=ctx2, domain_id=domain)
    node2 = rclpy.create_node("stranger2", context=ctx2, use_global_arguments=False)

    def spin_until(cond, what: str):
        def step():
            ex.spin_once(timeout_sec=0.05)
            return cond()

        return wait_until(step, 60, what, step=0.0)

    try:
        topic = f"{ns}/world/transitions"
        wrong = node2.create_publisher(String, topic, LOSSLESS)
        state = node.create_publisher(State, f"{ns}/world/state", LATCHED)
        status: list = []
        node.create_subscription(RecorderStatus, f"{ns}/recorder/status", status.append, LATCHED)
        rec = children(
            recorder_cmd(ns, bag_path=str(bag), allowed_dirs=str(tmp_path)),
            "recorder",
            ros_env(domain),
        )
        spin_until(
            lambda: status and f"{ns}/world/state" in status[-1].topics,
            "recorder recording world/state",
        )
        assert topic not in status[-1].topics  # only the stranger's type is offered so far
        right = node.create_publisher(Transition, topic, LOSSLESS)
        spin_until(
            lambda: topic in status[-1].topics and right.get_subscription_count() >= 1,
            "recorder recording the typed world/transitions",
        )
        _iface, _desc, trans = world_session(5)
        for t in trans:
            wrong.publish(String(data="{}"))
            right.publish(t)
        state.publish(State(world="w"))
        spin_until(lambda: scan(bag).get(topic, 0) >= 5, "5 transitions in the bag")
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        node2.destroy_node()
        rclpy.try_shutdown(context=ctx)
        rclpy.try_shutdown(context=ctx2)
    assert rec.stop() == 0, rec.text()
    with Bag(bag) as b:
        assert b.topics()[topic]["type"] == "mep_msgs/msg/Transition"
        assert [int(m.seq) for _t, m in b.mep("world/transitions")] == [1, 2, 3, 4, 5]


def test_a_recorder_that_joins_late_records_the_whole_replayed_history(children, tmp_path):
    """3,000 transitions are published before the recorder starts and 3,000 more while it joins (a
    training going on): the transient-local writer replays its history at once and the recorder
    keeps every one. (The loss a too shallow reader had shows only when the recorder is slower than
    the replay, on a loaded machine: docs/reliability.md; this test holds the replay itself.)"""
    import threading
    import time

    from mep_ros.bag.reader import Bag
    from mep_ros.bag.recover import scan

    domain = domain_id()
    tag = uuid.uuid4().hex[:8]
    ns, robot = f"/b{tag}", f"/rb{tag}"
    bag = tmp_path / "bag"
    n = 6000
    _iface, _desc, transitions = world_session(n)
    peer = Peer(domain, ns, robot)
    pub = peer.pubs["world/transitions"]

    def live() -> None:  # the second half at ~1 kHz, from another thread, while the recorder starts
        for t in transitions[n // 2 :]:
            pub.publish(t)
            time.sleep(0.001)

    try:
        for t in transitions[: n // 2]:
            pub.publish(t)
        # no world/history here: the copies are the record, read by the deep reader
        # (world_record:=false)
        rec = children(
            recorder_cmd(ns, bag_path=str(bag), allowed_dirs=str(tmp_path), world_record="false"),
            "recorder",
            ros_env(domain),
        )
        th = threading.Thread(target=live, daemon=True)
        th.start()
        th.join(60)
        topic = f"{ns}/world/transitions"
        wait_until(
            lambda: scan(bag).get(topic, 0) >= n or rec.p.poll() is not None,
            30,
            f"{n} transitions in the bag",
            step=0.2,
        )
    except AssertionError:
        pass  # the check below says how many
    finally:
        peer.close()
    assert rec.stop() == 0, rec.text()
    with Bag(bag) as b:
        seqs = sorted(int(m.seq) for _, m in b.mep("world/transitions"))
    assert seqs == list(range(1, n + 1)), f"{len(seqs)} of {n} recorded"


def test_what_dds_dropped_is_fetched_from_the_worlds_history_and_written_once(children, tmp_path):
    """A world whose topic lost every third transition and its last five (as a flood or a cut link
    would): the recorder fetches them from the world's ``world/history`` and the bag holds every seq
    exactly once; the seqs the history no longer held are counted in ``recorder/status``
    (unrecovered), the fetched ones too (recovered)."""
    from rclpy.executors import SingleThreadedExecutor

    from mep_msgs.msg import RecorderStatus, Transition
    from mep_msgs.srv import History
    from mep_msgs_py.qos import LATCHED, LOSSLESS
    from mep_ros.bag.reader import Bag
    from mep_ros.bag.recover import scan
    from mep_ros.client import SERVICE_QOS

    domain = domain_id()
    ns = f"/g{uuid.uuid4().hex[:8]}"
    bag = tmp_path / "bag"
    n, oldest_held = 300, 31
    _iface, _desc, transitions = world_session(n)
    shown = [t for t in transitions[: n - 5] if t.seq % 3]  # what the topic delivered
    lost = list(range(3, oldest_held, 3))  # dropped, and gone from the history too
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("gappy_world", namespace=ns, context=ctx, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    pub = node.create_publisher(Transition, "world/transitions", LOSSLESS)
    asked: list[tuple[int, int]] = []

    def history(req, res):
        asked.append((int(req.from_seq), int(req.max_count)))
        res.session, res.first_seq, res.last_seq = "s1", oldest_held, n
        res.transitions = [t for t in transitions[oldest_held - 1 :] if t.seq >= req.from_seq][
            : req.max_count or History.Request.MAX_COUNT
        ]
        return res

    status: list = []
    node.create_subscription(RecorderStatus, "recorder/status", status.append, LATCHED)

    def spin_until(cond, timeout, what):
        return wait_until(
            lambda: (ex.spin_once(timeout_sec=0.02), cond())[1], timeout, what, procs=[rec.p]
        )

    topic = f"{ns}/world/transitions"
    for t in shown:
        pub.publish(t)
    rec = children(
        recorder_cmd(ns, bag_path=str(bag), allowed_dirs=str(tmp_path), flush_period=0.05),
        "recorder",
        ros_env(domain),
    )
    try:
        # the world's history answers only once the recorder has what the topic replayed (the order
        # fixed)
        spin_until(
            lambda: scan(bag).get(topic, 0) >= len(shown),
            60,
            f"{len(shown)} replayed transitions in the bag",
        )
        node.create_service(History, "world/history", history, qos_profile=SERVICE_QOS)
        spin_until(
            lambda: status and status[-1].recovered + status[-1].unrecovered >= n - len(shown),
            60,
            "the recorder to fetch or count every missing seq",
        )
    finally:
        code = rec.stop()
        ex.shutdown(timeout_sec=1)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert code == 0, rec.text()
    assert (status[-1].unrecovered, status[-1].recovered) == (
        len(lost),
        n - len(shown) - len(lost),
    ), rec.text()
    with Bag(bag) as b:
        seqs = sorted(int(m.seq) for _, m in b.mep("world/transitions"))
    assert seqs == [s for s in range(1, n + 1) if s not in lost], (
        f"{len(seqs)} recorded, asked {asked[:10]}"
    )
    assert max(c for _, c in asked) > 1, "the last five were not fetched in one call"
    assert "fetched from the history" in rec.text()
