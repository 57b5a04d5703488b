"""SkillClient (mep_ros/client/skills.py) over a skill server in process: the facade over the
execute_skill action, its feedback and result."""

from __future__ import annotations

import pytest

from mep_msgs.msg import Reply
from mep_msgs.srv import (
    Execute,
    Reset,
)
from mep_msgs_py import names
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

from ..conftest import wait_until
from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def test_skill_client_facade_with_the_action(ros):
    import rclpy

    from mep_ros.client import SkillClient

    world = ros.start(WorldSim, world="mining", seed=8)
    ros.start(
        SkillServer, seed=8, train_steps=1500, feedback_period=0.0
    )  # 0: a feedback after every step
    node = rclpy.create_node("user_node", context=ros.context, namespace=ros.ns)
    try:
        sc = SkillClient(node)
        assert sc.wait_ready(15)
        wait_server(sc.caller)
        assert "necklace_to_1" in sc.list_skills()
        assert sc.train(timeout=120).report.steps == 1500
        sc.caller.call(Reset, names.WORLD_RESET)
        fbs = []
        r = sc.execute("necklace_to_1", budget=40, timeout=60, feedback_cb=fbs.append)
        assert r.skill == "necklace_to_1" and 0 < r.steps <= 40
        # feedback after every step, in order; the client waits a while for the last step's (a
        # topic, not the result's channel), and a client starved of CPU may miss some (a fresh-clone
        # CI run got 14 of 16)
        done = [f.steps_done for f in fbs]
        assert done == sorted(set(done)) and done[-1] <= r.steps, done
        assert len(fbs) >= r.steps // 2, done
        assert all(f.action for f in fbs) and len(fbs[-1].state) == 22
        if done[-1] == r.steps:
            assert list(fbs[-1].state) == list(r.end_state)
        assert sc.propose("stick_to_1").skill == "stick_to_1"
        r = sc.execute("no_such_skill_to_1", timeout=10.0)
        assert r.reply.code == Reply.UNKNOWN_SKILL
        # cancel lands within one step: the result reports what ran (a slow world: 200 ms a step, so
        # the cancel lands inside the execution, not after it)
        world.set_parameters([rclpy.parameter.Parameter("step_delay", value=0.2)])
        sc.caller.call(Reset, names.WORLD_RESET)
        call = sc.execute_async("necklace_to_1", budget=40, mode=Execute.Request.EXPLORE)
        wait_until(lambda: call.poll(0.02) or call.feedbacks >= 2, 30, "two feedbacks")
        if not call.done():
            seen = call.feedbacks
            call.cancel()
            res = call.result(30)
            assert res.cancelled and res.reply.code == Reply.CANCELLED
            assert res.steps <= seen + 2  # stopped at a step boundary (feedback in flight at most)
        sc.close()
    finally:
        node.destroy_node()
