"""Bad input through real processes: typed messages with wrong values are rejected and counted;
refusals are typed."""

from __future__ import annotations

import subprocess
import threading
import time
from typing import Any

import pytest

from mep_msgs_py import names

from ..conftest import wait_until
from ..kit.calls import act, execute, skill_list, wait_server

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]


def describe(c: Any) -> Any:
    """The world's ``WorldDescription`` through ``world/describe``."""
    from mep_msgs.srv import Describe

    return c.call(Describe, names.WORLD_DESCRIBE, timeout=10).description


def good_transition(desc: Any, session: str = "peer", seq: int = 1, action: int = 0) -> Any:
    """A valid Transition of the described world (all features 0 before; the action's effect
    after)."""
    from mep_msgs.msg import Transition

    n = len(desc.features)
    after = [False] * n
    for fv in desc.actions[action].effects:
        after[list(desc.features).index(fv.feature)] = bool(fv.value)
    return Transition(
        seq=seq,
        session=session,
        world=desc.name,
        action=desc.actions[action].name,
        action_index=action,
        before=[False] * n,
        after=after,
    )


def bad_transitions(desc: Any) -> list[Any]:
    """Well-typed Transitions that must each be rejected at the validation point."""
    n, k = len(desc.features), len(desc.actions)
    out = []
    for i, change in enumerate(
        [
            {"before": [False] * (n - 1)},
            {"before": [True] * (n + 1)},
            {"before": []},
            {"after": [False] * (n + 7)},
            {"after": [True] * 1000},
            {"action_index": k},
            {"action_index": 2**32 - 1},
            {"action": "fly"},
            {"action": "x" * 100_000},
            {"world": "baking"},
            {"session": "s" * 100_000},
        ]
    ):
        t = good_transition(desc, session=f"bad{i}", seq=10 + i)
        for key, value in change.items():
            setattr(t, key, value)
        out.append(t)
    return out


def publisher(
    procs: Any, msg_type: Any, topic: str, qos: Any, subscribers: int = 1
) -> tuple[Any, Any]:
    """A node and a publisher on ``topic``, once matched by ``subscribers`` subscriptions."""
    from rclpy.executors import SingleThreadedExecutor

    node = procs.node("peer")
    pub = node.create_publisher(msg_type, topic, qos)
    ex = SingleThreadedExecutor(context=procs.context)
    ex.add_node(node)
    wait_until(
        lambda: ex.spin_once(timeout_sec=0.05) or pub.get_subscription_count() >= subscribers,
        30,
        what=f"a subscriber of {topic}",
    )
    return node, pub


def observations(c: Any) -> int:
    return int(skill_list(c).observations)


def start_mining(procs: Any, seed: int = 1, **server: Any) -> Any:
    procs.start("world_sim", world="mining", seed=seed)
    procs.start("skill_server", seed=seed, autosave_period=0.0, autosave_observations=0, **server)
    c = procs.caller()
    wait_server(c)
    return c


def test_malformed_typed_transitions_rejected_counted_and_skills_still_work(procs):
    from mep_msgs.msg import Reply, Transition
    from mep_msgs_py.qos import LOSSLESS

    c = start_mining(procs)
    procs.start("goal_executor", goal="necklace=1", skill_timeout=10.0)
    desc = describe(c)
    _, pub = publisher(procs, Transition, names.WORLD_TRANSITIONS, LOSSLESS)
    cases = bad_transitions(desc)
    before = skill_list(c)
    for _ in range(3):
        for t in cases:
            pub.publish(t)
    sent = 3 * len(cases)
    wait_until(
        lambda: skill_list(c).rejected - before.rejected >= sent,
        30,
        what=f"{sent} rejections counted",
    )
    after = skill_list(c)
    assert after.rejected - before.rejected == sent and after.observations == before.observations, (
        after
    )
    for name, p in procs.procs.items():
        assert p.poll() is None, (name, procs.log(name)[-3000:])
    # still learning from good transitions of others (acts it did not cause), still serving skills
    for _ in range(5):
        assert act(c, "get_wood").reply.code == Reply.OK
    wait_until(lambda: observations(c) >= after.observations + 5, 20, what="5 foreign acts learned")
    r = execute(c, "wood_to_1")
    assert r.reply.code in (Reply.OK, Reply.FAILED) and r.success, r
    log = procs.log("skill_server")
    lines = log.count("rejected a message on world/transitions")
    assert 1 <= lines <= 6, log[-3000:]  # logged, but rate-limited (one line per 5 s)
    assert "Traceback" not in log and "x" * 1000 not in log  # a peer's huge text is not echoed
    print(
        f"bad typed transitions published: {sent} ({len(cases)} kinds x 3); rejected {sent}; log "
        f"lines {lines}"
    )


def test_many_stranger_sessions_teach_nothing_and_do_not_stop_learning(procs):
    """200 valid-looking transitions with distinct 60-character sessions on the world's topic: none
    is learned (only the world's own record teaches), each is counted, and later real steps are
    learned."""
    from mep_msgs.msg import Transition
    from mep_msgs_py.qos import LOSSLESS

    c = start_mining(procs, seed=2)
    desc = describe(c)
    _, pub = publisher(procs, Transition, names.WORLD_TRANSITIONS, LOSSLESS)
    n0 = observations(c)
    for i in range(200):
        pub.publish(good_transition(desc, session=f"{i:04d}".ljust(60, "s"), seq=1))
    wait_until(lambda: skill_list(c).rejected >= 200, 30, what="200 strangers' transitions counted")
    assert observations(c) == n0
    foreign = (
        procs.caller()
    )  # a second client acting on the world directly: the server did not cause these
    for i in range(20):
        act(foreign, "get_wood" if i % 2 else "get_stone")
    wait_until(
        lambda: observations(c) >= n0 + 20,
        20,
        what="20 real transitions learned after 200 strangers",
    )
    assert observations(c) == n0 + 20 and skill_list(c).rejected == 200


def test_foreign_high_seq_in_the_real_session_does_not_silence_learning(procs):
    """One Transition with world_sim's real session and seq 2**62: later real acts are still
    learned."""
    from mep_msgs.msg import Transition
    from mep_msgs.srv import Observe
    from mep_msgs_py.qos import LOSSLESS

    c = start_mining(procs, seed=3)
    desc = describe(c)
    session = c.call(Observe, names.WORLD_OBSERVE, timeout=5).state.session
    assert session
    _, pub = publisher(procs, Transition, names.WORLD_TRANSITIONS, LOSSLESS)
    foreign = (
        procs.caller()
    )  # a second client acting on the world directly: the server did not cause these
    for _ in range(3):
        act(foreign, "get_wood")
    wait_until(lambda: observations(c) >= 3, 20, what="3 real transitions learned")
    n0 = observations(c)
    pub.publish(good_transition(desc, session=session, seq=2**62))
    wait_until(
        lambda: observations(c) + skill_list(c).rejected > n0,
        20,
        what="the stranger's message taken",
    )
    n1 = observations(c)
    for i in range(20):
        act(foreign, "get_wood" if i % 2 else "get_stone")
        wait_until(
            lambda i=i: observations(c) >= n1 + i + 1,
            20,
            what=f"real transition {i + 1} of 20 learned",
        )


def set_parameter(c: Any, node: str, name: str, value: Any) -> Any:
    """``rcl_interfaces/SetParameters`` of one parameter of ``node``; its SetParametersResult."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return c.call(SetParameters, f"{node}/set_parameters", req, timeout=10).results[0]


def test_static_parameters_refused_at_run_time_and_train_steps_bounded(procs):
    c = start_mining(
        procs, seed=4, library_path=str(procs.tmp / "lib.json"), allowed_dirs=str(procs.tmp)
    )
    for name, value in (
        ("library_path", "/tmp/elsewhere.json"),
        ("allowed_dirs", "/"),
        ("gamma", 0.9),
        ("max_arms", 3),
        ("train_steps", 10**12),
        ("train_steps", 0),
        ("train_steps", "abc"),
    ):
        r = set_parameter(c, "skill_server", name, value)
        assert not r.successful and r.reason, (name, value, r)
        print(f"set {name} := {value!r}: refused: {r.reason}")
    r = set_parameter(
        c, "skill_server", "train_steps", 50
    )  # the one that is read at each use, within range
    assert r.successful, r
    from mep_msgs.srv import Train

    rep = c.call(Train, names.SKILL_SERVER_TRAIN, Train.Request(steps=0), timeout=60)
    assert rep.report.steps == 50, rep


@pytest.mark.parametrize(
    "param,value", [("train_steps", "abc"), ("act_timeout", "-1.0"), ("variant", "nope")]
)
def test_bad_parameter_at_start_is_a_one_line_error(procs, param, value):
    p = procs.start("skill_server", **{param: value})
    try:
        p.wait(60)
    except subprocess.TimeoutExpired:
        pytest.fail(
            f"skill_server with {param}:={value} did not exit: {procs.log('skill_server')[-2000:]}"
        )
    log = procs.log("skill_server")
    errors = [line for line in log.splitlines() if "error" in line]
    assert p.returncode == 1, log
    assert len(errors) == 1 and "Traceback" not in log, log
    assert f"skill_server: error: skill_server.{param}: got " in errors[0] and value in errors[0], (
        errors[0]
    )
    assert "; allowed: " in errors[0], errors[0]


def test_service_refusals_are_typed_and_clear(procs):
    from mep_msgs.msg import FeatureValue, Reply
    from mep_msgs.srv import (
        Cancel,
        Execute,
        ListSkills,
        LoadLibrary,
        Propose,
        Reset,
        Run,
        SaveLibrary,
        Train,
    )

    server = procs.start("skill_server", seed=2, train_steps=100000, world_timeout=0.0)
    c, c2 = procs.caller(), procs.caller()
    assert c.wait_for(Train, names.SKILL_SERVER_TRAIN, 30)
    # no world yet
    for srv, svc in (
        (Train, names.SKILL_SERVER_TRAIN),
        (LoadLibrary, names.SKILL_SERVER_LOAD),
        (SaveLibrary, names.SKILL_SERVER_SAVE),
    ):
        m = c.call(srv, svc, timeout=5)
        assert m.reply.code == Reply.NO_WORLD and "world" in m.reply.message, (svc, m)
    assert execute(c, "wood_to_1").reply.code == Reply.NO_WORLD
    assert c.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5).reply.code == Reply.NO_WORLD
    procs.start("world_sim", world="mining", seed=2)
    bad_goal = procs.start("goal_executor", name="bad_goal", goal="necklace=2")
    procs.start("goal_executor", goal="necklace=1")
    wait_server(c)
    # an unknown skill, a bad mode: typed refusals at once, no hang
    t0 = time.monotonic()
    r = execute(c, "unicorn_to_1", timeout=10)
    assert (
        r.reply.code == Reply.UNKNOWN_SKILL and "unicorn_to_1" in r.reply.message and not r.success
    ), r
    assert time.monotonic() - t0 < 5
    r = c.call(
        Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="wood_to_1", mode=7), timeout=10
    ).result
    assert r.reply.code == Reply.BAD_REQUEST and "mode" in r.reply.message, r
    r = c.call(Propose, names.SKILL_SERVER_PROPOSE, Propose.Request(skill="x" * 10_000), timeout=10)
    assert r.reply.code == Reply.UNKNOWN_SKILL and len(r.reply.message) < 1000, r.reply
    assert (
        c.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=10).reply.code == Reply.CONFIG
    )  # no library_path
    # a malformed default goal: the node refuses to start, naming it; an unknown goal feature in a
    # request
    bad_goal.wait(60)
    assert bad_goal.returncode == 1 and "necklace=2" in procs.log("bad_goal"), procs.log("bad_goal")
    assert "Traceback" not in procs.log("bad_goal")
    assert c.wait_for(Run, names.GOAL_EXECUTOR_RUN, 30)
    g = c.call(
        Run,
        names.GOAL_EXECUTOR_RUN,
        Run.Request(goal=[FeatureValue(feature="unicorn", value=True)]),
        timeout=30,
    ).result
    assert g.reply.code == Reply.BAD_REQUEST and "unicorn" in g.reply.message, g.reply
    # busy, and reset during a running request
    out: dict = {}
    th = threading.Thread(
        target=lambda: out.update(r=c.call(Train, names.SKILL_SERVER_TRAIN, timeout=60))
    )
    th.start()
    try:
        wait_until(lambda: skill_list(c2).busy, 10, what="busy")
        for srv, svc, req in (
            (Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill="wood_to_1")),
            (Propose, names.SKILL_SERVER_PROPOSE, Propose.Request(skill="wood_to_1")),
            (Train, names.SKILL_SERVER_TRAIN, None),
            (LoadLibrary, names.SKILL_SERVER_LOAD, None),
        ):
            m = c2.call(srv, svc, req, timeout=5)
            rep = m.result.reply if srv is Execute else m.reply
            assert rep.code == Reply.BUSY and "busy: train is running" in rep.message, (svc, rep)
        assert (
            c2.call(Reset, names.WORLD_RESET, timeout=5).reply.code == Reply.OK
        )  # reset under a running request
        assert c2.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=5).cancelled == "train"
    finally:
        th.join(30)
    r = out["r"]
    assert r.reply.code == Reply.CANCELLED and r.report.cancelled, r
    assert server.poll() is None


def test_orchestrator_takes_odd_feedback(tmp_path):
    from mep_msgs.msg import Feedback, RecorderStatus
    from mep_ros.orchestrator import Options, Session

    s = Session(Options(out=str(tmp_path / "o"), quiet=True))
    for fb in (
        Feedback(),
        Feedback(kind="train", done=5, total=0),
        Feedback(kind="train", done=10**9, total=1),
        Feedback(kind="x" * 10_000, done=2**32 - 1, total=2**32 - 1),
        Feedback(kind="train", done=1, total=3),
    ):
        s.link._on_feedback(fb)
    s.link._on_recorder(RecorderStatus())
    assert s.link.recorder_topics == []
