"""The robot bridge over the demo robot (real processes): world interface, guards, staleness, a
vanishing service."""

from __future__ import annotations

from typing import Any

import pytest

from mep_msgs.msg import Reply, Transition, WorldDescription
from mep_msgs_py import names
from mep_msgs_py.qos import LATCHED, LOSSLESS_LIVE

Cell = Any  # the fixture's class (test/kit/robot.py)

pytestmark = pytest.mark.ros


def test_describe_act_reset_and_transitions(cell: Cell) -> None:
    from mep_msgs.srv import Describe

    c = cell
    c.start_robot(flicker=0.0)  # exact readings: the detector does not flicker
    c.start_bridge()
    c.ready()
    seen: list[Transition] = []
    c.node.create_subscription(Transition, names.WORLD_TRANSITIONS, seen.append, LOSSLESS_LIVE)
    latched: list[WorldDescription] = []
    c.node.create_subscription(WorldDescription, names.WORLD_DESCRIPTION, latched.append, LATCHED)
    d = c.call(Describe, names.WORLD_DESCRIBE).description
    assert list(d.features) == ["arm_at_cup", "holding", "cup_on_shelf", "area_clear"]
    assert [a.name for a in d.actions] == ["grasp", "release", "move_to_cup", "move_to_shelf"]
    assert [(e.feature, e.value) for e in d.actions[2].effects] == [("arm_at_cup", True)]
    assert [(g.feature, g.value) for g in d.goal.values] == [("cup_on_shelf", True)]
    r = c.reset()
    assert r.reply.code == Reply.OK and r.state.episode == 1
    assert list(r.state.values) == [False, False, False, True]
    for action in ("move_to_cup", "grasp", "move_to_shelf", "release"):
        for _ in range(
            5
        ):  # the robot's hidden physics may fail a grasp or a motion; then try again
            res = c.act(action)
            assert res.reply.code == Reply.OK, res.reply.message
            after = res.transition.after
            if {
                "move_to_cup": after[0],
                "grasp": after[1],
                "move_to_shelf": not after[0],
                "release": after[2],
            }[action]:
                break
        else:
            pytest.fail(f"{action} never showed its effect")
    assert res.transition.after[2], "the cup is on the shelf"
    assert res.transition.action == "release" and res.transition.action_index == 1
    c.until(
        lambda: (c.spin(0.05), len(seen) >= res.transition.seq)[1],
        10,
        "the transitions on the topic",
    )
    assert [t.seq for t in seen] == list(range(1, res.transition.seq + 1))
    assert latched and latched[-1].name == "tabletop"
    bad = c.act("fly")
    assert bad.reply.code == Reply.UNKNOWN_ACTION and "fly" in bad.reply.message


def test_guard_blocks_unsafe_action_and_the_robot_never_gets_the_call(running: Cell) -> None:
    c = running
    c.sim("intrusion", True)
    c.until(lambda: not c.observe().state.values[3], 10, "area_clear to read false")
    before = c.counts()
    res = c.act("move_to_cup")
    assert res.reply.code == Reply.REFUSED
    assert (
        "guard of action 'move_to_cup'" in res.reply.message
        and "area_clear == 1" in res.reply.message
    )
    assert res.transition.seq == 0, "a refused step is not a transition"
    assert c.counts()["arm/move"] == before["arm/move"], "the robot received the call"
    ok = c.act("grasp")  # unguarded actions still run
    assert ok.reply.code == Reply.OK
    assert c.counts()["gripper/grip"] == before["gripper/grip"] + 1
    c.sim("intrusion", False)
    c.until(lambda: c.observe().state.values[3], 10, "area_clear to read true")
    assert c.act("move_to_cup").reply.code == Reply.OK
    assert c.counts()["arm/move"] == before["arm/move"] + 1


def test_stale_feature_refuses_acting_with_the_reason(running: Cell) -> None:
    c = running
    c.sim("mute_weight", True)
    obs = c.until(
        lambda: (o := c.observe()).reply.code == Reply.REFUSED and o, 10, "the weight to go stale"
    )
    assert "cup_on_shelf" in obs.reply.message and "shelf/weight" in obs.reply.message
    before = c.counts()
    res = c.act("grasp")
    assert res.reply.code == Reply.REFUSED
    assert (
        "the state is unknown" in res.reply.message
        and "feature 'cup_on_shelf'" in res.reply.message
    )
    assert "stale_after 0.5 s" in res.reply.message
    assert c.counts() == before, "a refused step reached the robot"
    c.sim("mute_weight", False)
    c.ready()
    assert c.act("grasp").reply.code == Reply.OK


def test_robot_service_disappears_and_returns(running: Cell) -> None:
    c = running
    assert c.act("release").reply.code == Reply.OK
    c.sim("gripper_offline", True)
    res = c.until(
        lambda: (r := c.act("grasp")).reply.code != Reply.OK and r,
        15,
        "the gripper service to vanish",
    )
    assert res.reply.code == Reply.WORLD_ERROR
    assert "gripper/grip" in res.reply.message
    assert "not available" in res.reply.message or "did not answer" in res.reply.message
    c.sim("gripper_offline", False)
    back = c.until(
        lambda: (r := c.act("grasp")).reply.code == Reply.OK and r,
        15,
        "the gripper service to return",
    )
    assert back.transition.seq > 0


def test_bridge_refuses_a_bad_robot_file_at_start(cell: Cell, tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        cell.tabletop.read_text().replace("std_msgs/msg/Float64", "std_msgs/msg/Float65")
    )
    assert cell.start_bridge(bad).wait(timeout=30) == 1
    log = cell.log("bridge")
    assert (
        f"{bad}: feature 'cup_on_shelf'.type: type 'std_msgs/msg/Float65' is not installed" in log
    ), log


def test_no_reset_and_a_call_that_times_out(cell: Cell, tmp_path) -> None:
    text = cell.tabletop.read_text()
    text = text[: text.index("reset:")] + "reset: none\n" + text[text.index("episode_length:") :]
    text = text.replace(
        "goal: {order: 1}                 # pose 1: above the cup\n    timeout: 3.0",
        "goal: {order: 1}\n    timeout: 1.0",
    )
    robot = tmp_path / "no_reset.yaml"
    robot.write_text(text)
    # the motion never fails by itself and takes 8 s: the robot accepts the goal well within the
    # call's 1 s (on a loaded machine too), then the call times out during the motion
    cell.start_robot(move_p=1.0, motion_time=8.0)
    cell.start_bridge(robot)
    cell.ready()
    r = cell.reset()
    assert r.reply.code == Reply.CONFIG and "declares no reset" in r.reply.message
    assert r.state.episode == 1 and r.state.step == 0
    before = cell.counts()["arm/move"]
    res = cell.act("move_to_cup")
    assert res.reply.code == Reply.WORLD_ERROR
    assert "action arm/move did not finish within 1 s" in res.reply.message, res.reply.message
    assert res.transition.seq == 1, "the robot got the goal: the step is a transition"
    assert cell.counts()["arm/move"] == before + 1
