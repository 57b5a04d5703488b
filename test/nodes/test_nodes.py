"""In-process tests of the nodes' typed services and actions, refusals and concurrency (real rclpy
over DDS)."""

from __future__ import annotations

import threading
import time

import pytest

from mep_msgs.msg import FeatureValue, Reply
from mep_msgs.srv import (
    Act,
    Cancel,
    Describe,
    Execute,
    ListSkills,
    LoadLibrary,
    Observe,
    Propose,
    Reset,
    Run,
    SaveLibrary,
    Train,
)
from mep_msgs_py import names
from mep_msgs_py.values import values_to_bits
from mep_ros.core.errors import ConfigError, MepError
from mep_ros.core.world import parse_goal
from mep_ros.nodes.goal_executor import GoalExecutor
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

from ..conftest import wait_until
from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


def test_world_sim_services(ros):
    ros.start(WorldSim, world="mining", seed=3)
    c = ros.caller()
    d = c.call(Describe, names.WORLD_DESCRIBE, timeout=15).description
    assert d.name == "mining" and "necklace" in d.features and len(d.actions) == 22
    n = len(d.features)
    t1 = c.call(Act, names.WORLD_ACT, Act.Request(action="get_wood")).transition
    t2 = c.call(Act, names.WORLD_ACT, Act.Request(action="make_stick")).transition
    assert t2.seq == t1.seq + 1 and t1.action == "get_wood" and t1.session == t2.session
    assert values_to_bits(t1.after, n) & 1 and list(t2.before) == list(t1.after)
    s = c.call(Observe, names.WORLD_OBSERVE).state
    assert list(s.values) == list(t2.after) and s.seq == t2.seq
    r = c.call(Reset, names.WORLD_RESET).state
    assert r.episode == 1 and r.step == 0 and not any(r.values) and r.true_features == []
    bad = c.call(Act, names.WORLD_ACT, Act.Request(action="fly"))
    assert bad.reply.code == Reply.UNKNOWN_ACTION and "fly" in bad.reply.message


def test_world_sim_bad_world_and_bad_parameter_are_refused(ros):
    with pytest.raises(MepError, match="no_such_world"):
        ros.start(WorldSim, world="no_such_world")
    with pytest.raises(
        ConfigError,
        match=r"^world_sim\.noise: got 2\.0; allowed: a number in \[-1\.0, 1\.0\] "
        r"\(default -1\.0\)$",
    ):
        ros.start(WorldSim, world="mining", noise=2.0)


def test_skill_server_without_world_says_so(ros):
    ros.start(SkillServer)
    c = ros.caller()
    r = c.call(Train, names.SKILL_SERVER_TRAIN, timeout=15)
    assert r.reply.code == Reply.NO_WORLD and "no world yet" in r.reply.message


def test_skill_server_services(ros, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    lib = tmp_path / "lib.json"
    ros.start(WorldSim, world="mining", seed=1)
    ros.start(SkillServer, seed=1, train_steps=300, library_path=str(lib), autosave_period=0.0)
    c = ros.caller()
    skills = wait_server(c)
    assert "necklace_to_1" in skills.skills and skills.world == "mining"
    r = c.call(Train, names.SKILL_SERVER_TRAIN, timeout=120)
    assert r.reply.code == Reply.OK and r.report.steps == 300 and r.report.arms > 0
    r = c.call(Train, names.SKILL_SERVER_TRAIN, Train.Request(steps=50), timeout=120)
    assert r.report.steps == 50 and r.report.total_steps >= 350
    p = c.call(Propose, names.SKILL_SERVER_PROPOSE, Propose.Request(skill="wood_to_1"), timeout=15)
    assert p.reply.code == Reply.OK and p.proposal.skill == "wood_to_1" and p.proposal.scores
    c.call(Reset, names.WORLD_RESET)
    res = c.call(
        Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="wood_to_1"), timeout=30
    ).result
    assert res.skill == "wood_to_1" and res.success and res.steps >= 1 and res.end_state[0]
    assert res.reply.code == Reply.OK
    m = c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30)
    assert m.reply.code == Reply.OK and lib.exists()
    m = c.call(LoadLibrary, names.SKILL_SERVER_LOAD, timeout=30)
    assert m.reply.code == Reply.OK and m.skills >= 22
    out = c.call(
        SaveLibrary, names.SKILL_SERVER_SAVE, SaveLibrary.Request(path="/etc/lib.json"), timeout=30
    )
    assert (
        out.reply.code == Reply.BAD_REQUEST
        and "outside the allowed directories" in out.reply.message
    )
    m = c.call(Cancel, names.SKILL_SERVER_CANCEL)
    assert m.reply.code == Reply.OK and "nothing" in m.reply.message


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


def test_every_refusal_is_typed_with_a_code(ros):
    ros.start(WorldSim, world="mining", seed=9)
    ros.start(SkillServer, seed=9, train_steps=50)
    c = ros.caller()
    wait_server(c)
    for req, code, text in (
        (Execute.Request(skill="unicorn_to_1"), Reply.UNKNOWN_SKILL, "no skill 'unicorn_to_1'"),
        (Execute.Request(skill="wood_to_1", mode=7), Reply.BAD_REQUEST, "mode: got 7"),
    ):
        r = c.call(Execute, names.SKILL_SERVER_EXECUTE, req, timeout=15).result
        assert not r.success and r.reply.code == code and text in r.reply.message
    r = c.call(Propose, names.SKILL_SERVER_PROPOSE, Propose.Request(skill="nope"), timeout=15)
    assert r.reply.code == Reply.UNKNOWN_SKILL
    r = c.call(Train, names.SKILL_SERVER_TRAIN, Train.Request(steps=10**8), timeout=15)
    assert r.reply.code == Reply.BAD_REQUEST and "at most" in r.reply.message
    r = c.call(LoadLibrary, names.SKILL_SERVER_LOAD, timeout=15)
    assert r.reply.code == Reply.CONFIG


def test_skill_budget_is_never_exceeded(ros):
    ros.start(WorldSim, world="mining", seed=11)
    ros.start(SkillServer, seed=11)
    c = ros.caller()
    wait_server(c)
    for budget in (1, 3, 7):
        c.call(Reset, names.WORLD_RESET)
        r = c.call(
            Execute,
            names.SKILL_SERVER_EXECUTE,
            Execute.Request(skill="necklace_to_1", budget=budget, mode=Execute.Request.EXPLORE),
            timeout=30,
        ).result
        assert r.steps <= budget and r.budget == budget


def test_skill_server_learns_from_others_transitions(ros):
    ros.start(WorldSim, world="mining", seed=2)
    server = ros.start(SkillServer, seed=2)
    c = ros.caller()
    wait_server(c)
    for a in ("get_wood", "make_stick", "get_stone", "make_stone_pickaxe"):
        c.call(Act, names.WORLD_ACT, Act.Request(action=a))
    wait_until(lambda: server.intake.learned >= 4, 10, "4 foreign transitions learned", spin=c.spin)
    assert server.intake.learned == 4  # each foreign transition once, none of its own
    c.call(
        Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="wood_to_1"), timeout=30
    )  # holds: no steps
    c.call(
        Execute,
        names.SKILL_SERVER_EXECUTE,
        Execute.Request(skill="gold_to_1", budget=5),
        timeout=30,
    )
    c.spin(0.5)
    assert c.call(ListSkills, names.SKILL_SERVER_LIST).list.observations == 4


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


def test_unknown_skill_and_world_gone(ros):
    world = ros.start(WorldSim, world="mining", seed=6)
    ros.start(SkillServer, seed=6, act_timeout=1.0)
    c = ros.caller()
    wait_server(c)
    for srv in list(
        world.services
    ):  # the world's services vanish: a skill call answers in bounded time
        world.destroy_service(srv)
    t0 = time.monotonic()
    r = c.call(
        Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="necklace_to_1"), timeout=30
    ).result
    assert not r.success and time.monotonic() - t0 < 15
    assert r.reply.code == Reply.WORLD_ERROR and "world" in r.reply.message


def test_slow_world_and_an_execution_whose_world_stops_answering(ros):
    """world_sim's step_delay (dynamic, 0..10 s) slows every act; an act not answered within
    act_timeout ends the execution at once with WORLD_ERROR naming world/act, and the late step is
    learned from the topic."""
    from rclpy.parameter import Parameter

    world = ros.start(WorldSim, world="mining", seed=4)
    server = ros.start(SkillServer, seed=4, act_timeout=0.5)
    c = ros.caller()
    wait_server(c)
    assert (
        c.call(Train, names.SKILL_SERVER_TRAIN, Train.Request(steps=300), timeout=60).reply.code
        == Reply.OK
    )
    r = world.set_parameters([Parameter("step_delay", value=10.5)])[0]
    assert not r.successful and "step_delay" in r.reason
    assert world.set_parameters([Parameter("step_delay", value=0.2)])[0].successful
    t0 = time.monotonic()
    c.call(Act, names.WORLD_ACT, Act.Request(action="get_wood"))
    assert time.monotonic() - t0 >= 0.2
    wait_until(lambda: server.intake.learned == 1, 10, "the foreign step learned", spin=c.spin)
    assert world.set_parameters([Parameter("step_delay", value=1.5)])[
        0
    ].successful  # slower than act_timeout
    c.call(Reset, names.WORLD_RESET)
    seq = world.seq
    t0 = time.monotonic()
    r = c.call(
        Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="wood_to_1"), timeout=30
    ).result
    took = time.monotonic() - t0
    assert r.reply.code == Reply.WORLD_ERROR and "world/act" in r.reply.message and not r.success, (
        r.reply.message
    )
    assert r.steps == 0 and took < 1.5  # one act_timeout, not the slow step, not outage_timeout
    wait_until(
        lambda: world.seq == seq + 1 and server.intake.learned == 2,
        10,
        "the late step learned from the topic",
        spin=c.spin,
    )
    assert world.set_parameters([Parameter("step_delay", value=0.0)])[0].successful
    c.call(Reset, names.WORLD_RESET)
    r = c.call(
        Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="wood_to_1"), timeout=30
    ).result
    assert r.reply.code == Reply.OK and r.success and r.steps >= 1, r.reply.message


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


def test_static_parameters_refuse_changes_at_run_time(ros):
    from rclpy.parameter import Parameter

    server = ros.start(SkillServer, seed=1)
    r = server.set_parameters([Parameter("library_path", value="/tmp/x.json")])[0]
    assert not r.successful and "read-only" in r.reason
    r = server.set_parameters([Parameter("train_steps", value=10**12)])[0]
    assert not r.successful
    r = server.set_parameters([Parameter("train_steps", value=100)])[0]
    assert r.successful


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
        assert len(fbs) == r.steps, [
            f.steps_done for f in fbs
        ]  # feedback after every step, all in before execute returns
        assert [f.steps_done for f in fbs] == list(range(1, r.steps + 1))
        assert (
            all(f.action for f in fbs)
            and len(fbs[-1].state) == 22
            and list(fbs[-1].state) == list(r.end_state)
        )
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


def test_a_peers_transitions_from_before_the_server_started_are_learned(ros):
    """A peer's world/transitions is subscribed transient local: the steps a peer took before this
    server (or its subscription) existed are learned too, once each (live-only learned none of
    them)."""
    peer = ros.ns + "_peer"
    ros.start(WorldSim, namespace=peer, world="mining", seed=5)
    pc = ros.caller(namespace=peer)
    actions = ["get_wood", "make_stick", "get_stone", "get_wood", "get_string"] * 6
    for a in actions:
        assert (
            pc.call(Act, names.WORLD_ACT, Act.Request(action=a), timeout=15).reply.code == Reply.OK
        )
    ros.start(WorldSim, world="mining", seed=1)
    ros.start(SkillServer, peers=peer, seed=1)
    c = ros.caller()
    wait_server(c)
    got = wait_until(
        lambda: (
            c.call(ListSkills, names.SKILL_SERVER_LIST).list.observations >= len(actions) or None
        ),
        20,
        f"the {len(actions)} steps the peer took before the server started",
        spin=c.spin,
    )
    assert got and c.call(ListSkills, names.SKILL_SERVER_LIST).list.observations == len(actions)


def test_action_feedback_at_the_default_period_ends_with_the_last_step(ros):
    """Default feedback_period (50 ms): fewer messages on a slow world, in order, the last step's
    always in."""
    import rclpy
    from rclpy.parameter import Parameter

    from mep_ros.client import SkillClient

    world = ros.start(WorldSim, world="mining", seed=9)
    ros.start(SkillServer, seed=9)
    node = rclpy.create_node("user_node2", context=ros.context, namespace=ros.ns)
    try:
        sc = SkillClient(node)
        assert sc.wait_ready(15)
        wait_server(sc.caller)
        # learned, so that the necklace's skill runs its whole chain (13 steps from a reset)
        assert sc.train(5000, timeout=300, until_learned=True).report.steps > 0
        assert world.set_parameters([Parameter("step_delay", value=0.02)])[
            0
        ].successful  # ~20 ms a step: slow
        sc.caller.call(Reset, names.WORLD_RESET)
        fbs = []
        r = sc.execute("necklace_to_1", budget=40, timeout=60, feedback_cb=fbs.append)
        assert r.steps >= 5, r
        done = [f.steps_done for f in fbs]
        assert (
            done == sorted(set(done)) and done[-1] == r.steps
        )  # increasing, ends with the last step
        assert len(fbs) < r.steps  # throttled: 20 ms steps, at most one feedback per 50 ms
        sc.close()
    finally:
        node.destroy_node()
