"""A goal run waits for a skill server busy with a long training at most busy_timeout, then ends
BUSY with the reason."""

from __future__ import annotations

import threading
import time

import pytest

from mep_msgs_py import names

from ..conftest import wait_until
from ..kit.calls import skill_list, wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(240)]


def test_goal_run_during_a_long_training_ends_busy_within_its_deadline(procs):
    """F7: goal_executor/run(budget=5) while the skill server trains for a million steps: answered
    BUSY within busy_timeout (2 s here) plus slack, naming the training and the parameter; no step
    spent."""
    from mep_msgs.msg import FeatureValue, Reply
    from mep_msgs.srv import Cancel, Run, Train

    procs.start("world_sim", world="mining", seed=1)
    procs.start(
        "skill_server", seed=1, train_steps=1_000_000, autosave_period=0.0, autosave_observations=0
    )
    procs.start("goal_executor", busy_timeout=2.0)
    c = procs.caller()
    wait_server(c)
    out: dict = {}
    trainer = (
        procs.caller()
    )  # a caller of its own (one shared by threads works too: test_shared_caller.py)
    th = threading.Thread(
        target=lambda: out.setdefault(
            "r", trainer.call(Train, names.SKILL_SERVER_TRAIN, timeout=200)
        ),
        daemon=True,
    )
    th.start()
    wait_until(lambda: skill_list(c).busy, 30, "the training to start", step=0.1)
    g = procs.caller()
    # the training moves the world: a run may find its goal met already (no skill called, answered
    # at once); with the learner of 2026-12-23 all 5 tries of a fresh-clone CI run found the
    # necklace made, so the test tries until a run has to wait (each met goal is an instant answer)
    for _ in range(500):
        t0 = time.monotonic()
        res = g.call(
            Run,
            names.GOAL_EXECUTOR_RUN,
            Run.Request(goal=[FeatureValue(feature="necklace", value=True)], budget=5),
            timeout=60,
            discovery_timeout=30,
        ).result
        took = time.monotonic() - t0
        if not res.success:
            break
    print(f"\n{res.reply.message} ({took:.1f} s)")
    assert res.reply.code == Reply.BUSY, (res.reply, res.steps, res.attempts, res.start_state)
    assert "train" in res.reply.message and "busy_timeout = 2 s" in res.reply.message, (
        res.reply.message
    )
    assert res.steps == 0 and res.attempts == 0 and took < 30, (res, took)
    assert skill_list(c).busy  # the training still runs: the goal run gave up, it did not stop it
    c.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=10)
    th.join(60)
    assert out["r"].report.cancelled, out
