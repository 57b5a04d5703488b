"""One ``ServiceCaller`` shared by threads: a long call on one thread does not hold up the calls of
another."""

from __future__ import annotations

import threading
import time

import pytest

from mep_msgs_py import names

from ..conftest import wait_until
from ..kit.calls import skill_list, wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(240)]


def test_one_caller_shared_by_threads_answers_each_while_a_training_runs(procs):
    """A training called on a second thread runs while the first thread lists the skills through the
    same caller.

    Before, a call held the caller's lock for its whole wait: the lists waited for the training's
    end (and then found the server idle).
    """
    from mep_msgs.srv import Cancel, Train

    procs.start("world_sim", world="mining", seed=2, step_delay=0.005)
    procs.start(
        "skill_server", seed=2, train_steps=5000, autosave_period=0.0, autosave_observations=0
    )
    c = procs.caller()
    wait_server(c)
    out: dict = {}
    th = threading.Thread(
        target=lambda: out.setdefault("r", c.call(Train, names.SKILL_SERVER_TRAIN, timeout=200)),
        daemon=True,
    )
    th.start()
    wait_until(lambda: skill_list(c).busy, 30, "the training to start", step=0.1)
    took = []
    for _ in range(10):
        t0 = time.monotonic()
        assert skill_list(
            c, timeout=10
        ).busy  # answered while the training (the other thread's call) runs
        took.append(time.monotonic() - t0)
    print(f"\n10 lists beside a training on one caller: slowest {max(took) * 1000:.0f} ms")
    assert th.is_alive() and "r" not in out
    c.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=10)
    th.join(60)
    assert out["r"].report.cancelled, out


def test_a_caller_whose_context_is_shut_down_mid_spin_says_so():
    """Ctrl-C ends the ROS context while another thread spins the caller: a CommunicationError
    naming that, not rclpy's RCLError from inside the executor."""
    import rclpy

    from mep_ros.client import ServiceCaller
    from mep_ros.core.errors import CommunicationError

    from ..conftest import domain_id

    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx, domain_id=domain_id())
    caller = ServiceCaller(context=ctx)
    out: list = []

    def spin() -> None:
        try:
            caller.spin(60)
            out.append(None)
        except Exception as e:
            out.append(e)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    # (shut down before or while it spins: either way the spin ends with the error)
    rclpy.shutdown(context=ctx)
    th.join(20)
    assert not th.is_alive(), "the spin went on after the context was shut down"
    assert isinstance(out[0], CommunicationError) and "shut down" in str(out[0]), repr(out[0])
