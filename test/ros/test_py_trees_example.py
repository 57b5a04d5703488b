"""The py_trees integration example runs learned skills in a behaviour tree."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import pytest

from mep_msgs.srv import ListSkills, Observe
from mep_msgs_py import names
from mep_msgs_py.values import values_to_bits
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

py_trees = pytest.importorskip("py_trees")
pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]


def load_example():
    path = Path(__file__).resolve().parents[2] / "examples" / "py_trees_skill.py"
    spec = importlib.util.spec_from_file_location("py_trees_skill", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_behaviour_tree_runs_skills(ros):
    ex = load_example()
    ros.start(WorldSim, world="mining", seed=0)
    ros.start(SkillServer, seed=0, feedback_period=0.0)  # 0: a feedback after every step
    c = ros.caller()
    end = time.monotonic() + 20
    while time.monotonic() < end and not c.call(ListSkills, names.SKILL_SERVER_LIST).list.world:
        c.spin(0.1)
    import rclpy
    node = rclpy.create_node("bt_test", context=ros.context, namespace=ros.ns)
    tree = ex.build_tree(node, ["wood_to_1", "stick_to_1"])
    try:
        tree.setup(timeout=15.0)
        ticks = 0
        running_seen = False
        end = time.monotonic() + 30
        while tree.root.status not in (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE) and time.monotonic() < end:
            tree.tick()
            ticks += 1
            running_seen |= tree.root.status == py_trees.common.Status.RUNNING
        assert running_seen, (ticks, tree.root.status, [(ch.status, ch.feedback_message) for ch in tree.root.children])
        assert tree.root.status == py_trees.common.Status.SUCCESS, [ch.feedback_message for ch in tree.root.children]
        results = [ch.result for ch in tree.root.children]
        assert [r.skill for r in results] == ["wood_to_1", "stick_to_1"] and all(r.success for r in results)
        assert all(ch.feedbacks == ch.result.steps for ch in tree.root.children)  # feedback per primitive step
        s = values_to_bits(c.call(Observe, names.WORLD_OBSERVE).state.values, 22)
        assert s & 0b10001 == 0b10001  # wood (bit 0) and stick (bit 4) hold in the world
    finally:
        tree.shutdown()
        node.destroy_node()
