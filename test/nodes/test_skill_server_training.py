"""skill_server's training in process (real rclpy over DDS): until learned by request or by
parameter, busy, cancel and answers while it trains, and the learner parameters under one name."""

from __future__ import annotations

import threading
import time

import pytest

from mep_msgs.msg import Reply
from mep_msgs.srv import (
    Cancel,
    Execute,
    ListSkills,
    Reset,
    Train,
)
from mep_msgs_py import names
from mep_ros.core.errors import ConfigError
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

from ..conftest import wait_until
from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def test_a_train_request_until_learned_stops_before_its_cap_and_says_why(ros):
    """The request's stop field: UNTIL_LEARNED stops once learned (steps the cap), by service and by
    action; a request of steps only (stop DEFAULT) trains as before: all its steps, or the
    parameter's."""
    from mep_msgs.action import Train as TrainAction
    from mep_ros.client import Goal, action_client, train_request

    ros.start(WorldSim, world="mining", seed=2)
    ros.start(SkillServer, seed=2, train_steps=300)
    c = ros.caller()
    wait_server(c)
    r = c.call(Train, names.SKILL_SERVER_TRAIN, Train.Request(steps=50), timeout=60)
    assert r.reply.code == Reply.OK and "stopped: budget" in r.reply.message
    rep = r.report
    assert (rep.steps, rep.budget, rep.until_learned, rep.stopped_because) == (
        50,
        50,
        False,
        "budget",
    )
    r = c.call(Train, names.SKILL_SERVER_TRAIN, timeout=60)  # steps 0: the parameter train_steps
    assert (r.report.steps, r.report.budget, r.report.stopped_because) == (300, 300, "budget")
    r = c.call(
        Train, names.SKILL_SERVER_TRAIN, train_request(5000, until_learned=True), timeout=120
    )
    rep = r.report
    assert r.reply.code == Reply.OK and rep.stopped_because == "learned" and rep.until_learned
    assert 0 < rep.steps < 5000 and rep.budget == 5000 and not rep.cancelled
    client = action_client(c.node, TrainAction, names.SKILL_SERVER_TRAIN_SKILLS)
    wait_until(client.server_is_ready, 15, "the train action server", spin=c.spin)
    fbs = []
    goal = Goal(
        client, TrainAction.Goal(steps=5000, stop=TrainAction.Goal.UNTIL_LEARNED), fbs.append
    )
    wait_until(goal.poll, 15, "the train goal to be accepted", spin=c.spin)
    fut = goal.handle.get_result_async()
    wait_until(fut.done, 120, "the train goal's result", spin=c.spin)
    res = fut.result().result
    assert (
        res.reply.code == Reply.OK
        and res.report.stopped_because == "learned"
        and res.report.steps < 5000
    )
    assert fbs and all(f.feedback.total == 5000 for f in fbs)
    r = c.call(Train, names.SKILL_SERVER_TRAIN, Train.Request(steps=10, stop=7), timeout=15)
    assert r.reply.code == Reply.BAD_REQUEST and "stop: got 7" in r.reply.message
    client.destroy()


def test_the_parameter_until_learned_decides_a_default_request_a_fixed_one_overrides_it(ros):
    ros.start(WorldSim, world="mining", seed=3)
    ros.start(SkillServer, seed=3, train_steps=5000, until_learned=True)
    c = ros.caller()
    wait_server(c)
    rep = c.call(Train, names.SKILL_SERVER_TRAIN, timeout=120).report
    assert rep.stopped_because == "learned" and rep.until_learned and rep.steps < 5000 == rep.budget
    rep = c.call(
        Train,
        names.SKILL_SERVER_TRAIN,
        Train.Request(steps=400, stop=Train.Request.FIXED),
        timeout=60,
    ).report
    assert (rep.steps, rep.until_learned, rep.stopped_because) == (400, False, "budget")


def test_busy_cancel_and_responsiveness_during_training(ros):
    """A long training run; meanwhile other calls are answered fast, a skill call is refused as
    busy, a reset of the world does not break it, and cancel stops it between two primitive
    steps."""
    ros.start(WorldSim, world="mining", seed=4)
    ros.start(SkillServer, seed=4, train_steps=200000)
    c, c2 = ros.caller(), ros.caller()
    wait_server(c)
    out: dict = {}
    th = threading.Thread(
        target=lambda: out.update(r=c.call(Train, names.SKILL_SERVER_TRAIN, timeout=120))
    )
    th.start()
    wait_until(
        lambda: c2.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5).list.busy,
        20,
        "training to start",
        spin=c2.spin,
    )
    lat = []
    for _ in range(10):
        t0 = time.monotonic()
        m = c2.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5).list
        lat.append(time.monotonic() - t0)
        assert m.busy and m.running == "train"
    assert max(lat) < 2.0, lat
    r = c2.call(
        Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="necklace_to_1"), timeout=5
    ).result
    assert r.reply.code == Reply.BUSY and "train is running" in r.reply.message
    assert c2.call(Train, names.SKILL_SERVER_TRAIN, timeout=5).reply.code == Reply.BUSY
    assert (
        c2.call(Reset, names.WORLD_RESET, timeout=5).reply.code == Reply.OK
    )  # reset during the run
    m = c2.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=5)
    assert m.cancelled == "train" and "cancelling train" in m.reply.message
    th.join(timeout=30)
    assert not th.is_alive()
    rep = out["r"]
    assert (
        rep.reply.code == Reply.CANCELLED and rep.report.cancelled and 0 < rep.report.steps < 200000
    )
    assert not c2.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5).list.busy


def test_learner_parameters_carry_mepconfig_ranges_and_docs_under_one_name(ros):
    server = ros.start(SkillServer, seed=1, variant="mep")
    gamma = server.describe_parameter("gamma")
    assert (
        "UCB exploration weight" in gamma.description and "(MepConfig.gamma)" in gamma.description
    )
    assert "allowed: a number in [0.0, inf)" in gamma.description
    assert gamma.floating_point_range[0].from_value == 0.0 and gamma.read_only
    assert server.get_parameter("max_depth").value == 4  # the variant's default
    assert server.describe_parameter("max_arms").integer_range[0].from_value == 2
    assert server.has_parameter("greedy_eval") and not server.has_parameter(
        "greedy"
    )  # one name per setting
    with pytest.raises(
        ConfigError, match="skill_server.greedy: no longer exists; set greedy_eval instead"
    ):
        ros.start(SkillServer, greedy=False)  # rclpy alone would ignore it silently
    with pytest.raises(
        ConfigError, match=r"skill_server\.delta: got 2\.0; allowed: a number in \[0\.0, 1\.0\)"
    ):
        ros.start(SkillServer, delta=2.0)
    with pytest.raises(
        ConfigError, match=r"skill_server\.delta: got 1\.0; allowed: a number in \[0\.0, 1\.0\)"
    ):
        ros.start(
            SkillServer, delta=1.0
        )  # the open bound: inside the ROS range, refused by MepConfig's spec
    with pytest.raises(
        ConfigError,
        match="skill_server.success_model: got 'tree'; allowed: one of 'svm', 'logistic', 'beta'",
    ):
        ros.start(SkillServer, success_model="tree")
