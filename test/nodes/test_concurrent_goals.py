"""Actions that answer: 50 and 200 concurrent goals on ``execute_skill`` and ``run_goal`` are each
answered at once.

One goal runs; every other one is accepted and ends at once with a typed BUSY result that says what
runs. The client is :class:`mep_ros.client.SkillClient`'s kind of action client (deep request
queues); the server's goal, cancel and result services are as deep (rclpy's default of 10 dropped 39
of 50 goals).
"""

from __future__ import annotations

import time

import pytest

from mep_msgs_py import names

from ..conftest import wait_until
from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.slow]

#: Seconds within which every goal must be answered. The defect this catches never answers (rclpy's
#: default depth of 10: 39 of 50 goals had no answer in 60 s). The acceptance figure, 2 s, is met on
#: a quiet machine (0.8 s at 200 goals, docs/ros.md); the time also holds this client's own work
#: (every status message lists every goal the server keeps, up to 200), and CI on a slow hour of the
#: host with 3 test workers saw 2.01 s, beside two benchmark jobs 12.5 s: a tighter bound here would
#: time the machine, not the server. The client waits 60 s for the goals it never hears of.
ANSWERED_WITHIN = 30.0


def _fire(
    procs, action_type, action_name, goal, n: int
) -> tuple[list[float], list[tuple[float, object]]]:
    """Send ``n`` goals at once: the seconds until each goal's response, and (seconds, result) of
    each result."""
    from rclpy.executors import SingleThreadedExecutor

    from mep_ros.client import Goal, GoalResult, action_client

    node = procs.node("goals")
    ex = SingleThreadedExecutor(context=procs.context)
    ex.add_node(node)
    cli = action_client(node, action_type, action_name)
    wait_until(
        lambda: cli.server_is_ready() or ex.spin_once(timeout_sec=0.05),
        30,
        what="the action server",
    )
    t0 = time.monotonic()
    sent = [
        Goal(cli, goal) for _ in range(n)
    ]  # a goal response lost to discovery is asked again (Goal's text)
    answered: dict[int, float] = {}
    pending: dict[int, object] = {}
    results: dict[int, tuple[float, object]] = {}
    while len(results) < n and time.monotonic() - t0 < 60:
        ex.spin_once(timeout_sec=0.01)
        for i, f in enumerate(sent):
            if i not in answered and f.poll():
                answered[i] = time.monotonic() - t0
                if f.handle is not None:
                    pending[i] = GoalResult(f.handle)  # a lost answer is asked again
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
    print(
        f"\n{n} {what} goals: every goal answered within {max(answered):.2f} s; {len(busy)} BUSY "
        "results, the "
        f"slowest {max(t for t, _ in busy):.2f} s after sending; {len(ran)} ran one after another"
    )
    assert len(results) == n  # every goal got a result (none lost)
    assert max(answered) < ANSWERED_WITHIN, sorted(answered)[
        -5:
    ]  # accepted (or rejected) in bounded time
    assert (
        busy
        and max(t for t, _ in busy) < ANSWERED_WITHIN
        and all("is running" in r.reply.message for _, r in busy)
    )
    assert len(busy) + len(ran) == n


@pytest.mark.parametrize("n", [50, 200])
def test_concurrent_execute_skill_goals_each_answered(procs, n):
    from mep_msgs.action import ExecuteSkill

    procs.start(
        "world_sim", world="mining", seed=3, step_delay=0.02
    )  # a slow robot: an execution takes a while
    procs.start("skill_server", seed=3)
    wait_server(procs.caller())
    _check(
        n,
        "execute_skill",
        *_fire(
            procs,
            ExecuteSkill,
            names.SKILL_SERVER_EXECUTE_SKILL,
            ExecuteSkill.Goal(skill="necklace_to_1", budget=40, mode=2),
            n,
        ),
    )


@pytest.mark.parametrize("n", [50, 200])
def test_concurrent_run_goal_goals_each_answered(procs, n):
    from mep_msgs.action import RunGoal
    from mep_msgs.msg import FeatureValue

    procs.start("world_sim", world="mining", seed=4, step_delay=0.02)
    procs.start("skill_server", seed=4)
    procs.start("goal_executor")
    wait_server(procs.caller())
    _check(
        n,
        "run_goal",
        *_fire(
            procs,
            RunGoal,
            names.GOAL_EXECUTOR_RUN_GOAL,
            RunGoal.Goal(goal=[FeatureValue(feature="necklace", value=True)], budget=40),
            n,
        ),
    )


def test_a_goal_whose_response_was_lost_is_still_had(procs):
    """:class:`mep_ros.client.Goal`: copies of a goal are harmless, and a goal whose first answer
    went elsewhere is had.

    The lost response is played by another client that sends the goal first with the same id (its
    answer goes to that client); the ``Goal`` then only ever hears rejections of copies, and settles
    it by the goal's result.
    """
    from rclpy.executors import SingleThreadedExecutor

    from mep_msgs.action import ExecuteSkill
    from mep_msgs.msg import Reply
    from mep_ros.client import Goal, action_client

    procs.start("world_sim", world="mining", seed=5)
    procs.start("skill_server", seed=5)
    wait_server(procs.caller())
    node = procs.node("goals")
    ex = SingleThreadedExecutor(context=procs.context)
    ex.add_node(node)
    first, cli = (
        action_client(node, ExecuteSkill, names.SKILL_SERVER_EXECUTE_SKILL) for _ in range(2)
    )
    wait_until(
        lambda: (
            (first.server_is_ready() and cli.server_is_ready()) or ex.spin_once(timeout_sec=0.05)
        ),
        30,
        what="the action server",
    )
    goal = ExecuteSkill.Goal(skill="wood_to_1", budget=20, mode=2)

    def settle(g: Goal) -> Goal:
        wait_until(lambda: g.poll() or ex.spin_once(timeout_sec=0.01), 30, what="the goal's answer")
        return g

    # copies sent every few ms while the first is answered: the first's acceptance wins, the copies
    # are refused
    fresh = Goal(cli, goal, resend=1e-3)
    wait_until(
        lambda: fresh.poll() or fresh.sent > 2, 5, what="copies"
    )  # no spin: no answer yet, so copies go
    settle(fresh)
    assert fresh.sent > 1 and fresh.handle is not None and not fresh.assumed
    res = fresh.handle.get_result_async()
    wait_until(lambda: res.done() or ex.spin_once(timeout_sec=0.05), 30, what="the result")
    assert res.result().result.result.reply.code == Reply.OK, res.result().result.result.reply

    # the answer to the first copy went to ``first``: the goal runs, ``Goal`` hears only refused
    # copies
    lost = first.send_goal_async(goal)
    wait_until(
        lambda: lost.done() or ex.spin_once(timeout_sec=0.05), 30, what="the first client's answer"
    )
    assert lost.result().accepted
    had = Goal(cli, goal, resend=1e-3, goal_id=lost.result().goal_id)
    wait_until(
        lambda: had.poll() or had.sent > 1, 5, what="a copy"
    )  # no spin: no answer yet, so a copy is sent
    settle(had)
    assert had.assumed and had.handle is not None and not had.rejected
    res = had.handle.get_result_async()
    wait_until(lambda: res.done() or ex.spin_once(timeout_sec=0.05), 30, what="the result")
    assert (
        res.result().result.result.skill == "wood_to_1"
        and res.result().result.result.reply.code == Reply.OK
    )
