"""skill_server in process (real rclpy over DDS): its typed services, refusals with codes, budgets,
others' transitions learned, a world that goes away or slows down, static parameters, and the
execute_skill action's feedback."""

from __future__ import annotations

import time

import pytest

from mep_msgs.msg import Reply
from mep_msgs.srv import (
    Act,
    Cancel,
    Execute,
    ListSkills,
    LoadLibrary,
    Propose,
    Reset,
    SaveLibrary,
    Train,
)
from mep_msgs_py import names
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

from ..conftest import wait_until
from ..kit.calls import wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]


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


def test_static_parameters_refuse_changes_at_run_time(ros):
    from rclpy.parameter import Parameter

    server = ros.start(SkillServer, seed=1)
    r = server.set_parameters([Parameter("library_path", value="/tmp/x.json")])[0]
    assert not r.successful and "read-only" in r.reason
    r = server.set_parameters([Parameter("train_steps", value=10**12)])[0]
    assert not r.successful
    r = server.set_parameters([Parameter("train_steps", value=100)])[0]
    assert r.successful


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
