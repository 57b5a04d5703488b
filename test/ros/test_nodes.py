"""In-process tests of the nodes' services, bad requests and concurrency (real rclpy over DDS)."""

from __future__ import annotations

import threading
import time

import pytest

from mep_msgs_py import names
from mep_msgs_py.messages import (GoalResult, Proposal, Reply, SkillList, SkillResult, State, TrainReport, Transition,
                                  WorldDescription)
from mep_ros.core.world import parse_goal
from mep_ros.nodes.goal_executor import GoalExecutor
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim
from mep_ros.core.errors import ConfigError

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def wait_skills(c, timeout=20.0) -> SkillList:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ok, m = c.call_json(names.SKILL_SERVER_LIST, timeout=10)
        if isinstance(m, SkillList) and m.world:
            return m
        c.spin(0.1)
    raise AssertionError("skill_server never connected to the world")


def test_world_sim_services(ros):
    ros.start(WorldSim, world="mining", seed=3)
    c = ros.caller()
    ok, d = c.call_json(names.WORLD_DESCRIBE, WorldDescription, timeout=15)
    assert ok and d.name == "mining" and "necklace" in d.features and len(d.actions) == 22
    text = c.call(names.WORLD_DESCRIBE).message
    for secret in ("condition", "noise", "wood == 1"):
        assert secret not in text  # the learner never sees conditions or noise
    ok, t1 = c.call_json(names.world_act("get_wood"), Transition)
    ok2, t2 = c.call_json(names.world_act("make_stick"), Transition)
    assert ok and ok2 and t2.seq == t1.seq + 1 and t1.action == "get_wood"
    assert t1.after & 1 and t2.before == t1.after
    ok, s = c.call_json(names.WORLD_OBSERVE, State)
    assert s.state == t2.after and s.seq == t2.seq
    ok, r = c.call_json(names.WORLD_RESET, State)
    assert ok and r.episode == 1 and r.step == 0 and r.state == 0


def test_world_sim_bad_world_is_refused(ros):
    from mep_ros.core.errors import MepError
    with pytest.raises(MepError, match="no_such_world"):
        ros.start(WorldSim, world="no_such_world")


def test_skill_server_without_world_says_so(ros):
    ros.start(SkillServer)
    c = ros.caller()
    ok, m = c.call_json(names.SKILL_SERVER_TRAIN, timeout=15)
    assert not ok and isinstance(m, Reply) and "no world yet" in m.message


def test_skill_server_services(ros, tmp_path):
    lib = tmp_path / "lib.json"
    ros.start(WorldSim, world="mining", seed=1)
    ros.start(SkillServer, seed=1, train_steps=300, library_path=str(lib), autosave_period=0.0)
    c = ros.caller()
    skills = wait_skills(c)
    assert "necklace_to_1" in skills.skills and skills.world == "mining"
    ok, rep = c.call_json(names.SKILL_SERVER_TRAIN, TrainReport, timeout=120)
    assert ok and rep.steps == 300 and rep.arms > 0
    ok, p = c.call_json(names.skill_propose("wood_to_1"), Proposal, timeout=15)
    assert ok and p.skill == "wood_to_1" and p.data["arms"]
    c.call(names.WORLD_RESET)
    ok, r = c.call_json(names.skill_execute("wood_to_1"), SkillResult, timeout=30)
    assert isinstance(r, SkillResult) and r.skill == "wood_to_1"
    assert r.success and r.steps >= 1 and r.end_state & 1
    ok, m = c.call_json(names.SKILL_SERVER_SAVE, Reply, timeout=30)
    assert ok and lib.exists()
    ok, m = c.call_json(names.SKILL_SERVER_LOAD, Reply, timeout=30)
    assert ok and m.data["skills"] >= 22
    ok, m = c.call_json(names.SKILL_SERVER_CANCEL, Reply)
    assert ok and "nothing" in m.message


def test_skill_server_learns_from_others_transitions(ros):
    ros.start(WorldSim, world="mining", seed=2)
    server = ros.start(SkillServer, seed=2)
    c = ros.caller()
    wait_skills(c)
    for a in ("get_wood", "make_stick", "get_stone", "make_stone_pickaxe"):
        c.call(names.world_act(a))
    end = time.monotonic() + 10
    while server.observations < 4 and time.monotonic() < end:
        time.sleep(0.1)
    assert server.observations == 4  # each foreign transition once, none of its own
    ok, r = c.call_json(names.skill_execute("wood_to_1"), SkillResult, timeout=30)  # already holds: 0 own steps
    time.sleep(0.5)
    assert server.observations == 4


def test_busy_cancel_and_responsiveness_during_training(ros):
    """A long training run; meanwhile other calls are answered fast, a skill call is refused as busy,
    a reset of the world does not break it, and cancel stops it between two primitive steps."""
    ros.start(WorldSim, world="mining", seed=4)
    ros.start(SkillServer, seed=4, train_steps=200000)
    c, c2 = ros.caller(), ros.caller()
    wait_skills(c)
    out: dict = {}

    def train() -> None:
        out["train"] = c.call_json(names.SKILL_SERVER_TRAIN, TrainReport, timeout=120)

    th = threading.Thread(target=train)
    th.start()
    time.sleep(1.0)
    lat = []
    for _ in range(10):
        t0 = time.monotonic()
        ok, m = c2.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=5)
        lat.append(time.monotonic() - t0)
        assert ok and m.busy
    assert max(lat) < 2.0, lat
    ok, m = c2.call_json(names.skill_execute("necklace_to_1"), timeout=5)
    assert not ok and isinstance(m, Reply) and m.data["code"] == "busy"
    ok, m = c2.call_json(names.SKILL_SERVER_TRAIN, timeout=5)
    assert not ok and "busy" in m.message
    ok, s = c2.call_json(names.WORLD_RESET, State, timeout=5)  # reset during the run
    assert ok
    ok, m = c2.call_json(names.SKILL_SERVER_CANCEL, Reply, timeout=5)
    assert ok and "cancelling train" in m.message
    th.join(timeout=30)
    assert not th.is_alive()
    ok, rep = out["train"]
    assert isinstance(rep, TrainReport) and rep.cancelled and 0 < rep.steps < 200000
    ok, m = c2.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=5)
    assert ok and not m.busy


def test_skill_call_while_one_runs_is_refused(ros):
    ros.start(WorldSim, world="mining", seed=5)
    ros.start(SkillServer, seed=5, execute_budget=100000, train_steps=0)
    c, c2 = ros.caller(), ros.caller()
    wait_skills(c)
    out: dict = {}
    th = threading.Thread(target=lambda: out.update(r=c.call_json(names.skill_execute("necklace_to_1"), timeout=60)))
    th.start()
    time.sleep(0.7)
    ok, m = c2.call_json(names.skill_execute("wood_to_1"), timeout=5)
    busy = not ok and isinstance(m, Reply) and m.data.get("code") == "busy"
    c2.call_json(names.SKILL_SERVER_CANCEL, timeout=5)
    th.join(timeout=30)
    assert not th.is_alive()
    ok, r = out["r"]
    assert isinstance(r, SkillResult)
    if r.steps > 50:  # it was still running when the second call came
        assert busy


def test_unknown_skill_and_world_gone(ros):
    world = ros.start(WorldSim, world="mining", seed=6)
    ros.start(SkillServer, seed=6, act_timeout=1.0)
    c = ros.caller()
    wait_skills(c)
    # destroy the world's services: the skill call must come back with success=False in bounded time
    for srv in list(world.mep_services):
        world.destroy_service(srv)
    t0 = time.monotonic()
    ok, m = c.call_json(names.skill_execute("necklace_to_1"), timeout=30)
    assert not ok and time.monotonic() - t0 < 15
    assert isinstance(m, Reply) and "world" in m.message


def test_parse_goal():
    assert parse_goal("necklace=1") == {"necklace": 1}
    assert parse_goal("a=1, b=0") == {"a": 1, "b": 0}
    for bad in ("", "necklace", "necklace=2", "=1", "a=1,b"):
        with pytest.raises(ConfigError):
            parse_goal(bad)


def test_goal_executor_runs_and_refuses_malformed_goals(ros):
    ros.start(WorldSim, world="mining", seed=7)
    ros.start(SkillServer, seed=7, train_steps=300)
    ge = ros.start(GoalExecutor, goal="wood=1,stick=1", max_steps=40)
    c = ros.caller()
    wait_skills(c)
    ok, res = c.call_json(names.GOAL_EXECUTOR_RUN, GoalResult, timeout=60)
    assert isinstance(res, GoalResult) and res.goal == {"wood": 1, "stick": 1}
    assert res.skills and res.skills[0] == "wood_to_1" and res.steps <= 40 + 40
    assert ok == res.success
    from rclpy.parameter import Parameter
    for bad, pattern in (("necklace=2", "bad part"), ("unicorn=1", "no feature 'unicorn'"), ("x", "bad part")):
        ge.set_parameters([Parameter("goal", value=bad)])
        ok, m = c.call_json(names.GOAL_EXECUTOR_RUN, timeout=30)
        assert not ok and isinstance(m, Reply) and pattern in m.message
    ok, m = c.call_json(names.GOAL_EXECUTOR_CANCEL, Reply)
    assert ok


def test_skill_client_facade(ros):
    import rclpy
    from mep_ros.client import SkillClient
    from mep_ros.core.errors import CommunicationError
    ros.start(WorldSim, world="mining", seed=8)
    ros.start(SkillServer, seed=8, train_steps=100)
    node = rclpy.create_node("user_node", context=ros.context, namespace=ros.ns)
    try:
        sc = SkillClient(node)
        assert sc.wait_ready(15)
        wait_skills(sc.caller)
        assert "necklace_to_1" in sc.list_skills()
        rep = sc.train(timeout=60)
        assert rep.steps == 100
        r = sc.execute("wood_to_1", timeout=30)
        assert isinstance(r, SkillResult) and r.success
        assert sc.propose("stick_to_1").skill == "stick_to_1"
        with pytest.raises(CommunicationError, match="no_such_skill_to_1/execute is not available"):
            sc.execute("no_such_skill_to_1", timeout=1.0)
        sc.close()
    finally:
        node.destroy_node()
