#!/usr/bin/env python3
"""A py_trees behaviour that runs a learned MEP skill through the skill server (non-blocking).

``RunSkill("necklace_to_1", node)`` starts ``skills/necklace_to_1/execute`` when it is first
ticked, returns RUNNING while the call is in flight (each tick spins the client once, so the
tree keeps ticking other behaviours), SUCCESS or FAILURE from the SkillResult, and cancels the
skill (``skill_server/cancel``) if the tree preempts it. Example tree: a Sequence that gets a
stone pickaxe, then the necklace.

Run against a live system (e.g. ``mep run --train-steps 5000 --episodes 0`` keeps nothing
running; start the nodes yourself, see docs/ros.md)::

    python examples/py_trees_skill.py --namespace /mep necklace_to_1
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import py_trees
import rclpy

from mep_msgs_py import names
from mep_msgs_py.messages import SkillResult, decode
from mep_ros.client import ServiceCaller
from mep_ros.core.errors import MepError


class RunSkill(py_trees.behaviour.Behaviour):
    """Execute one learned skill; SUCCESS when the skill reports success."""

    def __init__(self, skill: str, node: Any, timeout: float = 60.0, name: str | None = None,
                 tick_wait: float = 0.0) -> None:
        super().__init__(name or skill)
        self.skill = skill
        self.service = names.skill_execute(skill)
        self.caller = ServiceCaller(parent=node, name=f"bt_{names.sanitize_token(skill)}")
        self.timeout = timeout
        self.tick_wait = tick_wait  # how long one tick may wait for the reply (0 = never blocks)
        self.future: Any = None
        self.started = 0.0
        self.result: SkillResult | None = None

    def setup(self, **kwargs: Any) -> None:
        timeout = float(kwargs.get("timeout", 10.0))
        if not self.caller.wait_for(self.service, timeout):
            raise MepError(f"{self.name}: service {self.service} not available after {timeout} s")

    def initialise(self) -> None:
        self.result = None
        self.future = self.caller.call_async(self.service)
        self.started = time.monotonic()

    def update(self) -> py_trees.common.Status:
        if self.future is None:
            return py_trees.common.Status.FAILURE
        if not self.caller.poll(self.future, timeout=self.tick_wait):
            if time.monotonic() - self.started > self.timeout:
                self.feedback_message = f"timed out after {self.timeout} s"
                return py_trees.common.Status.FAILURE
            return py_trees.common.Status.RUNNING
        res = self.future.result()
        self.future = None
        try:
            msg = decode(res.message)
        except MepError:
            msg = None
        self.result = msg if isinstance(msg, SkillResult) else None
        self.feedback_message = getattr(msg, "message", res.message)[:120]
        ok = res.success and self.result is not None and self.result.success
        return py_trees.common.Status.SUCCESS if ok else py_trees.common.Status.FAILURE

    def terminate(self, new_status: py_trees.common.Status) -> None:
        if new_status == py_trees.common.Status.INVALID and self.future is not None:  # preempted
            self.caller.abandon(self.service, self.future)
            self.future = None
            try:
                self.caller.call(names.SKILL_SERVER_CANCEL, timeout=5.0)
            except MepError:
                pass

    def shutdown(self) -> None:
        self.caller.close()


def build_tree(node: Any, skills: list[str]) -> py_trees.trees.BehaviourTree:
    """A Sequence of RunSkill behaviours (memory: each child runs once, in order)."""
    root = py_trees.composites.Sequence("mep skills", memory=True)
    root.add_children([RunSkill(s, node) for s in skills])
    return py_trees.trees.BehaviourTree(root)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("skills", nargs="+", help="skills to run in sequence, e.g. stone_pickaxe_to_1 necklace_to_1")
    ap.add_argument("--namespace", default=names.DEFAULT_NAMESPACE)
    ap.add_argument("--timeout", type=float, default=120.0, help="give up after this many seconds")
    a = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node("mep_bt_example", namespace=a.namespace)
    tree = build_tree(node, a.skills)
    try:
        tree.setup(timeout=15.0)
        end = time.monotonic() + a.timeout
        while tree.root.status not in (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE):
            tree.tick()
            time.sleep(0.005)
            if time.monotonic() > end:
                break
        print(py_trees.display.unicode_tree(tree.root, show_status=True))
        return 0 if tree.root.status == py_trees.common.Status.SUCCESS else 1
    finally:
        tree.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
