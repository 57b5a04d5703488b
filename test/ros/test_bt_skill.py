"""A tree exported by ``mep library export --bt`` ticked by real BehaviorTree.CPP against running nodes."""

from __future__ import annotations

import time

import pytest

from mep_msgs.srv import ListSkills, Observe
from mep_msgs_py import names
from mep_msgs_py.values import values_to_bits
from mep_ros.cli import main as mep
from mep_ros.client import SkillClient
from mep_ros.core.learner import MepAgent, save_library
from mep_ros.core.port import LocalPort
from mep_ros.core.world_file import load_world
from mep_ros.nodes.skill_server import SkillServer
from mep_ros.nodes.world_sim import WorldSim

bt = pytest.importorskip("behaviortreepy")
pytestmark = [pytest.mark.ros, pytest.mark.timeout(240)]

GOAL = {"stone_pickaxe": 1}  # mining: wood, stick, wooden pickaxe, stone, then the stone pickaxe


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    world = load_world("mining")
    world.reset(seed=3)
    port = LocalPort(world)
    agent = MepAgent(port.interface, seed=3)
    agent.train(port, 3000)
    return save_library(agent, tmp_path_factory.mktemp("lib") / "mining.json")


def exported_tree(library, tmp_path, goal="stone_pickaxe=1"):
    out = tmp_path / "tree.xml"
    assert mep(["library", "export", str(library), "--world", "mining", "--bt", str(out), "--goal", goal]) == 0
    return out.read_text(encoding="utf-8")


def system(ros, library, step_delay=0.0):
    ros.start(WorldSim, world="mining", seed=0, step_delay=step_delay)
    ros.start(SkillServer, seed=0, library_path=str(library), allowed_dirs=str(library.parent), autosave_period=0.0,
              autosave_observations=0)
    c = ros.caller()
    end = time.monotonic() + 30
    while time.monotonic() < end and not c.call(ListSkills, names.SKILL_SERVER_LIST).list.skills:
        c.spin(0.1)
    import rclpy

    node = rclpy.create_node(f"bt_cpp_test_{time.monotonic_ns()}", context=ros.context, namespace=ros.ns)
    client = SkillClient(node)
    assert client.wait_ready(15.0)
    return c, node, client


def world_state(c) -> int:
    return values_to_bits(c.call(Observe, names.WORLD_OBSERVE).state.values, 22)


def test_exported_tree_reaches_the_goal(ros, library, tmp_path):
    from mep_ros.behavior_tree import SkillNodes, load_tree

    xml = exported_tree(library, tmp_path)
    assert 'BTCPP_format="4"' in xml and "<stone_pickaxe_to_1" in xml and "<TreeNodesModel>" in xml
    c, node, client = system(ros, library)
    try:
        nodes = SkillNodes(client, tick_wait=0.05)
        tree = load_tree(xml, nodes)
        world = load_world("mining")
        mask, want = world.goal_masks(GOAL)
        status, ticks, end = bt.NodeStatus.RUNNING, 0, time.monotonic() + 120
        while time.monotonic() < end:
            status = tree.tick_once()
            ticks += 1
            if status != bt.NodeStatus.RUNNING and world_state(c) & mask == want:
                break
            if status == bt.NodeStatus.FAILURE:  # the retries are spent: a fresh tree starts again
                tree = load_tree(xml, nodes)
        assert status == bt.NodeStatus.SUCCESS, [(r.skill, r.outcome) for r in nodes.runs]
        assert world_state(c) & mask == want
        assert ticks > 1 and nodes.runs and nodes.runs[-1].skill == "stone_pickaxe_to_1"
        assert all(r.result is not None and r.result.success for r in nodes.runs if r.outcome == "succeeded")
    finally:
        client.close()
        node.destroy_node()


def test_halting_the_tree_cancels_the_running_skill_within_one_step(ros, library, tmp_path):
    from mep_ros.behavior_tree import SkillNodes, load_tree

    xml = exported_tree(library, tmp_path)
    c, node, client = system(ros, library, step_delay=0.4)
    try:
        nodes = SkillNodes(client, tick_wait=0.02)
        tree = load_tree(xml, nodes)
        end = time.monotonic() + 60
        while time.monotonic() < end and not (nodes.runs and nodes.runs[-1].call.feedbacks >= 1):
            assert tree.tick_once() == bt.NodeStatus.RUNNING
        run = nodes.runs[-1]
        assert run.call.feedbacks >= 1 and not run.call.done()
        steps_at_halt = run.call.feedbacks
        tree.halt_tree()
        assert run.outcome == "halted"
        result = run.call.result(30.0)
        assert result.cancelled and not result.success
        assert result.steps <= steps_at_halt + 1, (result.steps, steps_at_halt)
    finally:
        client.close()
        node.destroy_node()
