"""Actions that answer: 50 and 200 concurrent goals on ``execute_skill`` and ``run_goal`` are each answered within 2 s.

One goal runs; every other one is accepted and ends at once with a typed BUSY result that says what runs.
The client is :class:`mep_ros.client.SkillClient`'s kind of action client (deep request queues); the
server's goal, cancel and result services are as deep (rclpy's default of 10 dropped 39 of 50 goals).
"""

from __future__ import annotations

import time

import pytest

from mep_msgs_py import names

from .conftest import wait_server, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _fire(procs, action_type, action_name, goal, n: int) -> tuple[list[float], list[tuple[float, object]]]:
    """Send ``n`` goals at once: the seconds until each goal's response, and (seconds, result) of each result."""
    from rclpy.executors import SingleThreadedExecutor

    from mep_ros.client import action_client

    node = procs.node("goals")
    ex = SingleThreadedExecutor(context=procs.context)
    ex.add_node(node)
    cli = action_client(node, action_type, action_name)
    wait_until(lambda: cli.server_is_ready() or ex.spin_once(timeout_sec=0.05), 30, what="the action server")
    t0 = time.monotonic()
    sent = [cli.send_goal_async(goal) for _ in range(n)]
    answered: dict[int, float] = {}
    pending: dict[int, object] = {}
    results: dict[int, tuple[float, object]] = {}
    while len(results) < n and time.monotonic() - t0 < 60:
        ex.spin_once(timeout_sec=0.01)
        for i, f in enumerate(sent):
            if i not in answered and f.done():
                answered[i] = time.monotonic() - t0
                gh = f.result()
                if gh.accepted:
                    pending[i] = gh.get_result_async()
                else:
                    results[i] = (answered[i], None)
        for i, r in list(pending.items()):
            if r.done():
                results[i] = (time.monotonic() - t0, r.result().result.result)
                del pending[i]
    cli.destroy()
    ex.shutdown(timeout_sec=1)
    node.destroy_node()
    return [answered.get(i, float("inf")) for i in range(n)], [results[i] for i in sorted(results)]


def _check(n: int, what: str, answered: list[float], results: list[tuple[float, object]]) -> None:
    from mep_msgs.msg import Reply

    busy = [(t, r) for t, r in results if r is not None and r.reply.code == Reply.BUSY]
    ran = [(t, r) for t, r in results if r is not None and r.reply.code != Reply.BUSY]
    print(f"\n{n} {what} goals: every goal answered within {max(answered):.2f} s; {len(busy)} BUSY results, the "
          f"slowest {max(t for t, _ in busy):.2f} s after sending; {len(ran)} ran one after another")
    assert len(results) == n  # every goal got a result (none lost)
    assert max(answered) < 2.0, sorted(answered)[-5:]  # accepted (or rejected) within 2 s
    assert busy and max(t for t, _ in busy) < 2.0 and all("is running" in r.reply.message for _, r in busy)
    assert len(busy) + len(ran) == n


@pytest.mark.parametrize("n", [50, 200])
def test_concurrent_execute_skill_goals_each_answered(procs, n):
    from mep_msgs.action import ExecuteSkill

    procs.start("world_sim", world="mining", seed=3, step_delay=0.02)  # a slow robot: an execution takes a while
    procs.start("skill_server", seed=3)
    wait_server(procs.caller())
    _check(n, "execute_skill", *_fire(procs, ExecuteSkill, names.SKILL_SERVER_EXECUTE_SKILL,
                                      ExecuteSkill.Goal(skill="necklace_to_1", budget=40, mode=2), n))


@pytest.mark.parametrize("n", [50, 200])
def test_concurrent_run_goal_goals_each_answered(procs, n):
    from mep_msgs.action import RunGoal
    from mep_msgs.msg import FeatureValue

    procs.start("world_sim", world="mining", seed=4, step_delay=0.02)
    procs.start("skill_server", seed=4)
    procs.start("goal_executor")
    wait_server(procs.caller())
    _check(n, "run_goal", *_fire(procs, RunGoal, names.GOAL_EXECUTOR_RUN_GOAL,
                                 RunGoal.Goal(goal=[FeatureValue(feature="necklace", value=True)], budget=40), n))
