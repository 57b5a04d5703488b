"""``mep bag info|report|learn|replay`` on typed bags written offline: no rclpy for the offline
commands, the old JSON format refused by name, learn equal to observing the same transitions, replay
republishing typed messages."""

from __future__ import annotations

import json
import subprocess
import sys
import uuid

import pytest

from ..conftest import domain_id, wait_until
from ..kit.bags import world_session, write_bag
from ..kit.procs import MEP, ros_env

pytestmark = [pytest.mark.timeout(240)]
rclpy = pytest.importorskip("rclpy")


def session_bag(path, n: int = 300):
    from mep_msgs.msg import GoalResult, Reply
    from mep_ros.ros.skill.messages import event_msg, snapshot_msg

    iface, desc, trans = world_session(n)
    snap = {
        "world": iface.name,
        "totals": {"skills": 1, "arms": 1, "retired": 0, "steps": n},
        "skills": [
            {
                "skill": "x_to_1",
                "feature": iface.features[1],
                "value": 1,
                "attempts": 2,
                "successes": 1,
                "arms": [{"arm": [iface.actions[0]], "n_s": 1, "n_t": 2, "length": 1}],
            }
        ],
    }
    msgs = [("world/description", desc)] + [
        (rel, t) for t in trans for rel in ("world/transitions", "world/record")
    ]
    msgs += [("world/transitions", trans[0])]  # a duplicate (session, seq): learned once
    msgs += [
        (
            "skill_server/events",
            event_msg({"event": "arm_created", "skill": "x_to_1", "arm": ["a"]}, ()),
        )
    ]
    msgs += [("skill_server/library", snapshot_msg(snap, 0))]
    msgs += [
        (
            "goal_executor/result",
            GoalResult(reply=Reply(code=0, message="ok"), success=True, steps=4, run=1),
        )
    ]
    return iface, trans, write_bag(path, msgs)


def test_info_report_learn_import_no_rclpy(tmp_path):
    iface, trans, bag = session_bag(tmp_path / "bag")
    code = f"""
import json, sys
import mep_ros.bag.cli as c
info = c.bag_info({str(bag)!r})
rep = c.bag_report({str(bag)!r}, {str(tmp_path / "r.png")!r})
lib = c.learn_from_bag({str(bag)!r}, {str(tmp_path / "lib.json")!r})
rclpy = sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy')
print(json.dumps({{"rclpy": rclpy, "info": info, "rep": rep, "lib": lib}}))
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["rclpy"] == []
    assert out["info"]["topics"]["/mep/world/transitions"] == {
        "type": "mep_msgs/msg/Transition",
        "count": len(trans) + 1,
        "durability": ["volatile"],
    }
    assert out["info"]["topics"]["/mep/world/description"]["durability"] == ["transient_local"]
    assert out["lib"]["transitions"] == len(trans) and out["lib"]["world"] == iface.name
    assert (
        out["rep"]["episodes"] == 1 and out["rep"]["library"]["arms"] == 1 and "png" in out["rep"]
    )


def test_learn_equals_observing_the_transitions(tmp_path):
    from mep_ros.bag.cli import learn_from_bag
    from mep_ros.core.learner import MepAgent, MepConfig, save_library
    from mep_ros.ros.world.messages import read_transition

    iface, trans, bag = session_bag(tmp_path / "bag")
    r = learn_from_bag(str(bag), str(tmp_path / "from_bag.json"), seed=3)
    agent = MepAgent(iface, MepConfig(), seed=3)
    for t in trans:
        s = read_transition(t, iface)
        agent.observe(s.before, s.action, s.after)
    save_library(agent, tmp_path / "direct.json")
    assert r["transitions"] == len(trans) and r["skills"] == len(agent.skill_names())
    assert (tmp_path / "from_bag.json").read_text() == (tmp_path / "direct.json").read_text()


def test_old_json_format_refused_by_name(tmp_path):
    from std_msgs.msg import String

    bag = write_bag(
        tmp_path / "old", [("world/transitions", String(data='{"type": "transition", "seq": 1}'))]
    )
    for cmd in (
        ["info", str(bag)],
        ["report", str(bag)],
        ["learn", str(bag), "--out", str(tmp_path / "l.json")],
    ):
        p = subprocess.run([*MEP, "bag", *cmd], capture_output=True, text=True, timeout=60)
        assert p.returncode == 1, p.stdout + p.stderr
        assert (
            "old mep JSON-in-std_msgs/msg/String format" in p.stderr
            and "/mep/world/transitions" in p.stderr
        )


def test_a_bag_without_description_says_so(tmp_path):
    from mep_ros.bag.cli import learn_from_bag
    from mep_ros.core.errors import BagError

    _iface, _desc, trans = world_session(3)
    bag = write_bag(tmp_path / "b", [("world/transitions", t) for t in trans])
    with pytest.raises(BagError, match="no world/description"):
        learn_from_bag(str(bag), str(tmp_path / "l.json"))


@pytest.mark.ros
def test_replay_republishes_typed_transitions(tmp_path, children):
    from rclpy.executors import SingleThreadedExecutor

    from mep_msgs.msg import Transition
    from mep_msgs_py.qos import LOSSLESS_LIVE

    _iface, trans, bag = session_bag(tmp_path / "bag", 120)
    domain = domain_id()
    ns = f"/replay{uuid.uuid4().hex[:6]}"
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("replay_sink", context=ctx, use_global_arguments=False)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got: list = []
    node.create_subscription(Transition, f"{ns}/world/transitions", got.append, LOSSLESS_LIVE)
    try:
        p = children(
            [
                *MEP,
                "bag",
                "replay",
                str(bag),
                "--rate",
                "0",
                "--namespace",
                ns,
                "--topics",
                "/mep/world/transitions",
                "--wait",
                "30",
            ],
            "replay",
            ros_env(domain),
        )

        def received() -> bool:
            ex.spin_once(timeout_sec=0.05)
            return len(got) >= len(trans) + 1

        wait_until(
            received, 60, f"{len(trans) + 1} replayed transitions (got {len(got)})", step=0.0
        )
        assert p.p.wait(30) == 0, p.text()
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert [m.seq for m in got] == [t.seq for t in trans] + [trans[0].seq]
    assert [list(m.after) for m in got[:-1]] == [list(t.after) for t in trans]
