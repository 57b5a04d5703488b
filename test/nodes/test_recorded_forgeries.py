"""A recording under attack, learned offline as strictly as live; use_sim_time not to be turned
against a node.

Real world_sim, skill_server, goal_executor and recorder processes over real DDS. A peer sets
``use_sim_time:=true`` on every node: each refuses in one line (the skill server was started with
sim time by its operator and no /clock: its housekeeping is steady, so it still learns what others
do while idle). A forger publishes on ``world/transitions`` one raw message whose ``bool[]`` length
field says 2^31 (its bytes made here), copies of the world's real session with other content for the
seqs about to be made, copies of another session and of seqs the world never makes; a third party
makes the real steps through ``world/act``. ``mep bag learn`` reads the whole bag and learns exactly
the real steps: what the world's history says, copied by the recorder to ``world/record``; every
forged copy is refused; the idle skill server learned the same steps live.
"""

from __future__ import annotations

import pytest

from mep_msgs_py import names

from ..bag.test_bad_messages import bad_transition_bytes
from ..conftest import wait_until
from ..kit.calls import skill_list, wait_server
from .test_bad_input import describe, good_transition, publisher
from .test_teaching import _real_steps

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(300)]

REAL = 200


def refuse_sim_time(c) -> None:
    """A peer's ``use_sim_time:=true`` on each node: refused in one line naming it; nobody's value
    changed."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    on = Parameter(
        name="use_sim_time",
        value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True),
    )
    for node in ("world_sim", "skill_server", "goal_executor", "recorder"):
        assert c.wait_for(SetParameters, f"{node}/set_parameters", 30), node
        r = c.call(
            SetParameters,
            f"{node}/set_parameters",
            SetParameters.Request(parameters=[on]),
            timeout=10,
        )
        got = (
            c.call(
                GetParameters,
                f"{node}/get_parameters",
                GetParameters.Request(names=["use_sim_time"]),
                timeout=10,
            )
            .values[0]
            .bool_value
        )
        print(
            f"{node}: set use_sim_time -> {r.results[0].successful} ({r.results[0].reason}); now "
            f"{got}"
        )
        assert (
            not r.results[0].successful and "use_sim_time: set at start only" in r.results[0].reason
        ), node
        assert got is (
            node == "skill_server"
        )  # the operator's start value stays; nobody else's changed


def test_forged_and_undecodable_copies_are_recorded_and_never_learned(procs):
    from rclpy.executors import SingleThreadedExecutor

    from mep_msgs.msg import Transition
    from mep_msgs.srv import Observe
    from mep_msgs_py.qos import LOSSLESS

    bag = procs.tmp / "bag"
    procs.start("world_sim", world="mining", seed=3)
    recorder = procs.start("recorder", bag_path=str(bag), discovery_period=0.1)
    procs.start(
        "skill_server", seed=3, autosave_period=0.0, autosave_observations=0, use_sim_time=True
    )
    procs.start("goal_executor")
    c = procs.caller()
    wait_server(c)
    refuse_sim_time(c)
    desc = describe(c)
    session = c.call(Observe, names.WORLD_OBSERVE, timeout=10).state.session
    node, pub = publisher(procs, Transition, names.WORLD_TRANSITIONS, LOSSLESS, subscribers=2)
    ex = SingleThreadedExecutor(context=procs.context)
    ex.add_node(node)

    forged = []
    for k in range(
        1, 51
    ):  # the real session's next seqs, before the world makes them (other content than a
        forged.append(
            good_transition(desc, session=session, seq=k, action=21)
        )  # third party's get_wood/stone)
    forged += [good_transition(desc, session="forger", seq=k) for k in range(1, 26)]
    forged += [good_transition(desc, session=session, seq=10**6 + k) for k in range(25)]
    for m in forged:
        pub.publish(m)
    raw_pub = node.create_publisher(Transition, names.WORLD_TRANSITIONS, LOSSLESS)
    wait_until(
        lambda: ex.spin_once(timeout_sec=0.05) or raw_pub.get_subscription_count() >= 2,
        30,
        what="the recorder to match the raw publisher",
    )
    raw_pub.publish(bad_transition_bytes(good_transition(desc, session=session, seq=5)))
    assert _real_steps(procs.caller(), REAL) == REAL
    wait_until(
        lambda: _record_count(bag) >= REAL,
        60,
        what=f"{REAL} steps in the bag's world record",
        step=0.2,
    )
    # live: the idle skill server (sim time, no /clock) learned the real steps and no forged one
    wait_until(
        lambda: skill_list(c).observations >= REAL,
        60,
        what=f"the {REAL} real steps learned live, idle",
    )
    lst = skill_list(c)
    print(
        f"live: learned {lst.observations}, rejected {lst.rejected}, unrecovered {lst.unrecovered}"
    )
    assert (lst.observations, lst.unrecovered, lst.busy) == (REAL, 0, False)
    assert procs.stop("recorder") == 0, procs.log("recorder")[-3000:]
    print(procs.log("recorder")[-600:])
    assert recorder.returncode == 0

    from mep_ros.bag.cli import learn_from_bag

    # offline, in this process (the nodes are the real processes; test/bag/test_bad_messages.py runs
    # the CLI)
    r = learn_from_bag(str(bag), str(procs.tmp / "lib.json"))
    print(
        {k: r[k] for k in ("transitions", "refused_by_reason", "confirmed_copies", "undecodable")}
    )
    assert (
        r["undecodable"]["undecodable"] == 1
        and "2147483648" in r["undecodable"]["first"][0]["error"]
    )
    assert r["from_record"] and r["transitions"] == REAL and r["confirmed_copies"] == REAL
    assert r["refused"] == len(forged) and r["refused_by_reason"] == {
        "forged (not what the world recorded for its seq)": 50,
        "another session than the world's": 25,
        "not in the world's record": 25,
    }, r


def _record_count(bag) -> int:
    from mep_ros.bag.recover import scan

    return sum(n for t, n in scan(bag).items() if t.endswith("/world/record"))
