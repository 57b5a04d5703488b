"""goal_executor in process (real rclpy over DDS): goals parsed, run within their budget, bad goals
refused (as requests and as a start parameter)."""

from __future__ import annotations

import pytest

from mep_msgs.msg import FeatureValue, Reply
from mep_msgs.srv import (
    Cancel,
    Reset,
    Run,
)
from mep_msgs_py import names
from mep_ros.core.errors import ConfigError
from mep_ros.core.world import parse_goal
from mep_ros.nodes.goal_executor import GoalExecutor
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def test_parse_goal():
    assert parse_goal("necklace=1") == {"necklace": 1}
    assert parse_goal("a=1, b=0") == {"a": 1, "b": 0}
    for bad in ("", "necklace", "necklace=2", "=1", "a=1,b"):
        with pytest.raises(ConfigError):
            parse_goal(bad)


def test_goal_executor_runs_within_budget_and_refuses_bad_goals(ros):
    ros.start(WorldSim, world="mining", seed=7)
    ros.start(SkillServer, seed=7, train_steps=300)
    ros.start(GoalExecutor, goal="wood=1,stick=1", max_steps=40)
    c = ros.caller()
    wait_server(c)
    res = c.call(Run, names.GOAL_EXECUTOR_RUN, timeout=60).result
    assert {(g.feature, g.value) for g in res.goal} == {("wood", True), ("stick", True)}
    assert res.skills and res.skills[0] == "wood_to_1" and res.steps <= 40
    for budget in (1, 2, 5):
        c.call(Reset, names.WORLD_RESET)
        res = c.call(
            Run,
            names.GOAL_EXECUTOR_RUN,
            Run.Request(goal=[FeatureValue(feature="necklace", value=True)], budget=budget),
            timeout=60,
        ).result
        assert res.steps <= budget and res.budget == budget
    r = c.call(
        Run,
        names.GOAL_EXECUTOR_RUN,
        Run.Request(goal=[FeatureValue(feature="unicorn", value=True)]),
        timeout=30,
    ).result
    assert (
        not r.success
        and r.reply.code == Reply.BAD_REQUEST
        and "unknown feature 'unicorn'" in r.reply.message
    )
    m = c.call(Cancel, names.GOAL_EXECUTOR_CANCEL)
    assert m.reply.code == Reply.OK and m.cancelled == ""


def test_goal_executor_bad_goal_parameter_fails_at_start(ros):
    with pytest.raises(ConfigError, match="necklace=2"):
        ros.start(GoalExecutor, goal="necklace=2")
