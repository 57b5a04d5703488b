"""Process faults of the nodes (real processes): a world that goes away mid-execution and comes
back, and a cancel that stops an execution between two primitive steps."""

from __future__ import annotations

import threading
import time

import pytest

from mep_msgs_py import names

from ..conftest import wait_until
from ..kit.calls import execute, skill_list, wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(400)]


def test_world_killed_mid_execution_then_back(procs):
    """Skill calls in a loop (and then a training run) while world_sim is killed: the call in flight
    returns success=False naming the world within act_timeout + slack; when a world comes back the
    server serves again."""
    from mep_msgs.msg import Reply
    from mep_msgs.srv import Train

    procs.start("world_sim", world="mining", seed=3)
    procs.start("skill_server", seed=3, act_timeout=1.0, execute_budget=100000, train_steps=100000)
    c, c2 = procs.caller(), procs.caller()
    wait_server(c)
    out: dict = {"calls": []}
    stop = threading.Event()

    def go() -> None:
        skills = ["necklace_to_1", "wood_to_1", "stone_pickaxe_to_1", "iron_to_1"]
        i = 0
        while not stop.is_set():
            r = execute(c, skills[i % 4], timeout=30)
            out["calls"].append((time.monotonic(), r))
            i += 1
            if r.reply.code == Reply.WORLD_ERROR:
                return

    th = threading.Thread(target=go)
    th.start()
    wait_until(lambda: len(out["calls"]) >= 3, 20, what="skill calls served")
    procs.kill9("world_sim")
    t_kill = time.monotonic()
    th.join(20)
    stop.set()
    assert not th.is_alive()
    t, r = out["calls"][-1]
    assert r.reply.code == Reply.WORLD_ERROR and "world" in r.reply.message and not r.success, r
    assert t - t_kill < 6.0  # bounded by act_timeout (1 s) + slack
    assert skill_list(c2).world == "mining"  # still serving
    t0 = time.monotonic()
    m = c2.call(Train, names.SKILL_SERVER_TRAIN, timeout=30)  # no world: a clear refusal, bounded
    assert (
        m.reply.code == Reply.WORLD_ERROR
        and "world" in m.reply.message
        and time.monotonic() - t0 < 6.0
    ), m
    # the world comes back (a new session): the server reconnects and serves again
    procs.start("world_sim", name="world2", world="mining", seed=4)

    def served() -> bool:
        return execute(c2, "wood_to_1", timeout=10).reply.code in (Reply.OK, Reply.FAILED)

    wait_until(served, 30, "skill served by the restarted world", step=0.5)


def test_cancel_stops_between_two_primitive_steps(procs):
    """A running request (training: the long one) is cancelled; it stops on a step boundary."""
    procs.start("world_sim", world="mining", seed=5)
    procs.start("skill_server", seed=5, train_steps=100000)
    c, c2 = procs.caller(), procs.caller()
    wait_server(c)
    from mep_msgs.msg import Reply, Transition
    from mep_msgs.srv import Cancel, Observe, Train
    from mep_msgs_py.qos import LOSSLESS_LIVE

    seen: list = []
    sub = c2.node.create_subscription(
        Transition, names.WORLD_TRANSITIONS, seen.append, LOSSLESS_LIVE
    )
    wait_until(
        lambda: c2.spin(0.05) or sub.get_publisher_count() >= 1,
        20,
        what="world/transitions matched",
    )
    out: dict = {}
    th = threading.Thread(
        target=lambda: out.update(r=c.call(Train, names.SKILL_SERVER_TRAIN, timeout=60))
    )
    th.start()
    wait_until(lambda: c2.spin(0.05) or len(seen) >= 20, 30, what="training under way")
    m = c2.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=5)
    assert (
        m.reply.code == Reply.OK
        and m.cancelled == "train"
        and "cancelling train" in m.reply.message
    ), m
    t0 = time.monotonic()
    th.join(10)
    assert not th.is_alive() and time.monotonic() - t0 < 5
    r = out["r"]
    assert r.reply.code == Reply.CANCELLED and r.report.cancelled and 0 < r.report.steps < 100000, r
    try:
        wait_until(
            lambda: c2.spin(0.05) or len(seen) >= r.report.steps, 30, what="every step's transition"
        )
    except (
        AssertionError
    ) as e:  # say which: a transition lost on the topic, or a step counted that the world never ran
        w = c2.call(Observe, names.WORLD_OBSERVE, timeout=5).state
        raise AssertionError(
            f"{e}: {len(seen)} transitions seen of {r.report.steps} steps reported; the world's "
            "seq "
            f"{w.seq}, the last seen {seen[-1].seq if seen else None}"
        ) from None
    s = c2.call(Observe, names.WORLD_OBSERVE, timeout=5).state
    n = len(seen)
    c2.spin(1.0)  # the absence of further steps: nothing to wait for
    assert len(seen) == n  # nothing runs after the reply
    assert (
        n == r.report.steps and s.seq == seen[-1].seq
    )  # every step completed, none half-done, none after
    # the world is where the last step left it, unless training had just begun an episode (a reset)
    # when cancelled
    assert list(s.values) == list(seen[-1].after) or (
        s.step == 0 and s.episode > seen[-1].episode
    ), (s, seen[-1])
