"""Oversized messages are refused before they are kept: 600 transitions with a 1 MiB string leave
RSS and the bag flat."""

from __future__ import annotations

import os
import threading
import time

import pytest

from mep_msgs_py import names

from ..conftest import wait_until
from ..kit.calls import skill_list, wait_server

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(600)]

MIB = 2**20


def rss(pid: int) -> int:
    """Resident set size of process ``pid`` in bytes (``/proc/<pid>/status`` VmRSS)."""
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


class Peak:
    """The highest RSS of some processes, sampled every 50 ms until stopped."""

    def __init__(self, pids: dict[str, int]) -> None:
        self.pids, self.peak, self.stop = pids, {k: 0 for k in pids}, threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.wait(0.05):
            for k, pid in self.pids.items():
                try:
                    self.peak[k] = max(self.peak[k], rss(pid))
                except OSError:
                    pass

    def done(self) -> dict[str, int]:
        self.stop.set()
        self.thread.join()
        return self.peak


def test_600_transitions_of_1_mib_are_refused_before_they_are_kept(procs):
    """F1: the skill server's intake and the recorder refuse (and count) each 1 MiB transition: RSS
    grows by less than 250 MiB per node, training included (before: +1,092 MB skill server, +1,460
    MB recorder) and the bag stays small."""
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from mep_msgs.msg import RecorderStatus, Transition
    from mep_msgs.srv import Cancel, Train
    from mep_msgs_py.qos import LATCHED

    procs.start("world_sim", world="mining", seed=1)
    server = procs.start(
        "skill_server", seed=1, train_steps=1_000_000, autosave_period=0.0, autosave_observations=0
    )
    recorder = procs.start("recorder", bag_path=str(procs.tmp / "bag"), discovery_period=0.2)
    c = procs.caller()
    wait_server(c)
    node = procs.node("big")
    status: list[RecorderStatus] = []
    node.create_subscription(RecorderStatus, "recorder/status", status.append, LATCHED)
    pub = node.create_publisher(
        Transition,
        names.WORLD_TRANSITIONS,
        QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=64,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        ),
    )  # as the world

    executor = SingleThreadedExecutor(context=procs.context)
    executor.add_node(node)

    def spin_until(cond, timeout, what):
        def step():
            executor.spin_once(timeout_sec=0.05)
            return cond()

        return wait_until(step, timeout, what, step=0.0)

    spin_until(
        lambda: pub.get_subscription_count() >= 2,
        60,
        "the skill server and the recorder to subscribe",
    )
    spin_until(
        lambda: status and any(t.endswith("/world/transitions") for t in status[-1].topics),
        60,
        "the recorder to record world/transitions",
    )
    trainer, out = (
        procs.caller(),
        {},
    )  # a training runs meanwhile: the worker is busy, nothing is learned
    th = threading.Thread(
        target=lambda: out.setdefault(
            "r", trainer.call(Train, names.SKILL_SERVER_TRAIN, timeout=300)
        ),
        daemon=True,
    )
    th.start()
    wait_until(lambda: skill_list(c).busy, 30, "the training to start", step=0.1)
    # the training's first success model loads scikit-learn's SVM (+86 MiB, once, lazily): counted
    # in the base, not as what the flood left behind (it was, and put the skill server's figure near
    # the bound by itself)
    wait_until(
        lambda: "sklearn/svm/_libsvm" in open(f"/proc/{server.pid}/maps").read(),
        60,
        "the training's first success model (scikit-learn's SVM loaded)",
        step=0.1,
    )
    base = {"skill_server": rss(server.pid), "recorder": rss(recorder.pid)}
    peak = Peak({"skill_server": server.pid, "recorder": recorder.pid})
    rejected0 = skill_list(c).rejected
    noise = os.urandom(MIB // 2).hex()  # 1 MiB of text that zstd cannot shrink
    t0 = time.monotonic()
    for i in range(600):
        pub.publish(
            Transition(
                seq=10**9 + i,
                session=noise[i:] + noise[:i],
                world="mining",
                action="get_wood",
                action_index=0,
                before=[False] * 22,
                after=[True] + [False] * 21,
            )
        )
        if (
            i % 20 == 19
        ):  # paced by the readers' acknowledgements: the 64-deep history never overwrites one
            assert pub.wait_for_all_acked(Duration(seconds=120)), f"message {i} not acknowledged"
    seconds = time.monotonic() - t0
    try:
        spin_until(
            lambda: status and status[-1].oversized >= 600, 60, "600 refusals by the recorder"
        )
        recorder_ok = ""
    except AssertionError:
        recorder_ok = (
            f"recorder {status[-1] if status else None}; log {procs.log('recorder')[-3000:]}"
        )
    kept = {"skill_server": rss(server.pid), "recorder": rss(recorder.pid)}
    top = peak.done()
    bag = sum(p.stat().st_size for p in (procs.tmp / "bag").iterdir())
    refused_in_training = skill_list(c).rejected - rejected0
    print(
        f"\n600 x 1 MiB transitions in {seconds:.1f} s during a training; bag {bag / MIB:.2f} MiB; "
        f"{refused_in_training} refused by the skill server during the training"
    )
    for k in base:
        print(
            f"{k}: RSS {base[k] / MIB:.0f} MiB before, peak {top[k] / MIB:.0f}, after "
            f"{kept[k] / MIB:.0f} "
            f"(+{(kept[k] - base[k]) / MIB:.0f} MiB kept, +{(top[k] - base[k]) / MIB:.0f} MiB peak)"
        )
    c.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=10)
    th.join(120)
    try:
        spin_until(
            lambda: skill_list(c).rejected - rejected0 >= 600,
            120,
            "600 refusals by the skill server",
        )
    except AssertionError:
        raise AssertionError(
            f"{skill_list(c).rejected - rejected0} refused; log {procs.log('skill_server')[-3000:]}"
        ) from None
    assert not recorder_ok, recorder_ok
    # What a node keeps is the DDS reader's payload pool (Fast DDS keeps the buffers it grew: at
    # most the 64 samples the sender's history holds in flight, 1 MiB each) plus, for the skill
    # server, the training's own growth (measured +1 to +89 MiB in 12 s without any message; the
    # base is taken once the training has loaded scikit-learn: before that, 2026-12-23, +167 to +248
    # MiB at 61bb060 and +189 to +309 MiB after it, 86 MiB of it the SVM's import during the flood;
    # since: +23 to +24 MiB in four runs, the recorder +62 to +85 MiB). Measured earlier +70 to +129
    # MiB for the skill server (the high end beside 4 CPU burners; +24 MiB since the drain below),
    # +32 to +140 MiB for the recorder (how far its reader fell behind at worst decides how many 1
    # MiB buffers the pool grew); before the size check +848 and +505 MiB; before the intake drained
    # the reader at each spin (one hint per act call read, the rest waiting in the 10,000-deep
    # reader) +447 MiB for the skill server on a loaded machine. The bound, 250 MiB, sits under half
    # of each broken figure.
    for k in base:
        assert kept[k] - base[k] < 250 * MIB, (k, base[k], kept[k])
    assert bag < 8 * MIB, bag
    assert status[-1].dropped == 0 and not status[-1].stopped, status[-1]
    executor.remove_node(node)
