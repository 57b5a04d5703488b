"""The py_trees integration example runs learned skills in a behaviour tree: in sequence, under a
Timeout, pre-empted."""

from __future__ import annotations

import time

import pytest

from mep_msgs.msg import Reply
from mep_msgs.srv import Observe
from mep_msgs_py import names
from mep_msgs_py.values import values_to_bits

from ..kit.paths import EXAMPLES, load_file
from ..kit.skill_system import SkillSystem

py_trees = pytest.importorskip("py_trees")
pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]
Status = py_trees.common.Status


def load_example():
    return load_file(EXAMPLES / "py_trees_skill.py")


@pytest.fixture(scope="module")
def system(mining_1000):
    """world_sim and a skill_server on the 1,000-step Mining library (necklace_to_1: 13 steps) for
    the module, real nodes over DDS, and a node for the trees: ``(node, caller, fresh)``."""
    s = SkillSystem(mining_1000)
    try:
        yield s.node, s.c, s.fresh
    finally:
        s.close()


def tick_until_done(tree, timeout=30.0, until=None):
    end = time.monotonic() + timeout
    while tree.root.status not in (Status.SUCCESS, Status.FAILURE) and time.monotonic() < end:
        tree.tick()
        if until is not None and until():
            return
    assert tree.root.status in (Status.SUCCESS, Status.FAILURE), tree.root.status


def test_behaviour_tree_runs_skills(system):
    node, c, fresh = system
    ex = load_example()
    fresh(0.0)
    tree = ex.build_tree(node, ["wood_to_1", "stick_to_1"])
    try:
        tree.setup(timeout=15.0)
        ticks = 0
        running_seen = False
        end = time.monotonic() + 30
        while tree.root.status not in (Status.SUCCESS, Status.FAILURE) and time.monotonic() < end:
            tree.tick()
            ticks += 1
            running_seen |= tree.root.status == Status.RUNNING
        assert running_seen, (
            ticks,
            tree.root.status,
            [(ch.status, ch.feedback_message) for ch in tree.root.children],
        )
        assert tree.root.status == Status.SUCCESS, [
            ch.feedback_message for ch in tree.root.children
        ]
        results = [ch.result for ch in tree.root.children]
        assert [r.skill for r in results] == ["wood_to_1", "stick_to_1"] and all(
            r.success for r in results
        )
        assert all(
            ch.feedbacks == ch.result.steps for ch in tree.root.children
        )  # feedback per primitive step
        s = values_to_bits(c.call(Observe, names.WORLD_OBSERVE).state.values, 22)
        assert s & 0b10001 == 0b10001  # wood (bit 0) and stick (bit 4) hold in the world
    finally:
        tree.shutdown()


def test_timeout_decorator_cancels_the_running_skill(system):
    """py_trees' Timeout stops its child (tick-driven, no timer thread): the goal is cancelled at
    the next step."""
    node, _, fresh = system
    ex = load_example()
    fresh(0.1)  # necklace_to_1 from the start: 13 steps, 1.3 s at least
    skill = ex.RunSkill("necklace_to_1", node)
    tree = py_trees.trees.BehaviourTree(py_trees.decorators.Timeout("timeout", skill, duration=0.3))
    try:
        tree.setup(timeout=15.0)
        t0 = time.monotonic()
        tick_until_done(tree)
        assert tree.root.status == Status.FAILURE and tree.root.feedback_message == "timed out"
        assert time.monotonic() - t0 < 0.3 + 2.0
        assert skill.result is None and len(skill.cancelled) == 1
        result = skill.cancelled[0].result(30.0)
        assert result.cancelled and not result.success and result.reply.code == Reply.CANCELLED, (
            result
        )
    finally:
        tree.shutdown()


def test_a_higher_priority_branch_preempts_the_running_skill(system):
    """A Selector without memory: when the condition before the skill succeeds, the running skill is
    stopped."""
    node, _, fresh = system
    ex = load_example()
    fresh(0.4)  # a step takes longer than a cancel takes to arrive, even on a loaded machine
    done = {"now": False}

    class Enough(py_trees.behaviour.Behaviour):
        def update(self):
            return Status.SUCCESS if done["now"] else Status.FAILURE

    skill = ex.RunSkill("necklace_to_1", node)
    root = py_trees.composites.Selector(
        "first that works", memory=False, children=[Enough("enough"), skill]
    )
    tree = py_trees.trees.BehaviourTree(root)
    try:
        tree.setup(timeout=15.0)
        tick_until_done(tree, until=lambda: skill.feedbacks >= 1)
        assert skill.status == Status.RUNNING
        steps = skill.feedbacks
        done["now"] = True
        tree.tick()
        assert root.status == Status.SUCCESS and skill.status == Status.INVALID
        result = skill.cancelled[0].result(30.0)
        assert result.cancelled and result.steps <= steps + 1, (result.steps, steps)
    finally:
        tree.shutdown()
