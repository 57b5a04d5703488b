#!/usr/bin/env python3
"""A py_trees behaviour that runs a learned MEP skill through the skill server's ExecuteSkill
action.

``RunSkill("necklace_to_1", node)`` sends an ``ExecuteSkill`` goal when it is first ticked,
returns RUNNING while the skill runs (each tick spins the client once, so the tree keeps ticking
other behaviours; ``feedback_message`` shows the steps done and the action just taken),
SUCCESS or FAILURE from the typed SkillResult, and cancels the goal whenever it is stopped while the
skill runs: pre-empted by a higher-priority branch, a ``py_trees.decorators.Timeout`` around it, or
its own ``timeout`` (the skill stops at its next step boundary; :attr:`RunSkill.cancelled` keeps the
call for its result). Example tree: a Sequence of skills; Ctrl-C or ``--timeout`` stops it and
cancels the running skill (exit code 130 / 1).

Run against a ready system (``mep serve`` in another terminal prints the namespace and domain)::

    ROS_DOMAIN_ID=<id> python examples/py_trees_skill.py --namespace /mep wood_to_1 stick_to_1
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import py_trees
import rclpy
from rclpy.signals import SignalHandlerOptions

from mep_msgs.msg import SkillResult
from mep_msgs_py import names
from mep_ros.client import SkillCall, SkillClient
from mep_ros.core.errors import MepError


class RunSkill(py_trees.behaviour.Behaviour):
    """Execute one learned skill; SUCCESS when the skill reports success."""

    def __init__(
        self,
        skill: str,
        node: Any,
        budget: int = 0,
        timeout: float = 60.0,
        name: str | None = None,
        tick_wait: float = 0.0,
    ) -> None:
        super().__init__(name or skill)
        self.skill = skill
        self.client = SkillClient(node)
        self.budget = budget
        self.timeout = timeout
        self.tick_wait = tick_wait  # how long one tick may wait (0 = never blocks)
        self.call: SkillCall | None = None
        self.cancelled: list[
            SkillCall
        ] = []  # calls cancelled while running (their results say how they ended)
        self.started = 0.0
        self.result: SkillResult | None = None
        self.feedbacks = 0

    def setup(self, **kwargs: Any) -> None:
        timeout = float(kwargs.get("timeout", 10.0))
        if not self.client.wait_ready(timeout):
            raise MepError(f"{self.name}: the skill server is not available after {timeout} s")

    def initialise(self) -> None:
        self.result = None
        self.call = self.client.execute_async(
            self.skill, budget=self.budget, feedback_cb=self._on_feedback
        )
        self.started = time.monotonic()

    def _on_feedback(self, fb: Any) -> None:
        self.feedbacks += 1
        self.feedback_message = f"step {fb.steps_done}/{fb.budget}: {fb.action}"

    def update(self) -> py_trees.common.Status:
        if self.call is None:
            return py_trees.common.Status.FAILURE
        if not self.call.poll(self.tick_wait):
            if time.monotonic() - self.started > self.timeout:
                self.feedback_message = f"timed out after {self.timeout} s"
                self._cancel()
                return py_trees.common.Status.FAILURE
            return py_trees.common.Status.RUNNING
        self.result = self.call.result(0.0)
        self.call = None
        self.feedback_message = self.result.reply.message[:120]
        return (
            py_trees.common.Status.SUCCESS
            if self.result.success
            else py_trees.common.Status.FAILURE
        )

    def terminate(self, new_status: py_trees.common.Status) -> None:
        self._cancel()  # a call still here was stopped before its result: pre-empted or timed out

    def _cancel(self) -> None:
        if self.call is not None:
            self.call.cancel()
            self.cancelled.append(self.call)
            self.call = None

    def shutdown(self) -> None:
        self.client.close()


def build_tree(node: Any, skills: list[str]) -> py_trees.trees.BehaviourTree:
    """A Sequence of RunSkill behaviours (memory: each child runs once, in order)."""
    root = py_trees.composites.Sequence("mep skills", memory=True)
    root.add_children([RunSkill(s, node) for s in skills])
    return py_trees.trees.BehaviourTree(root)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "skills", nargs="+", help="skills to run in sequence, e.g. stone_pickaxe_to_1 necklace_to_1"
    )
    ap.add_argument("--namespace", default=names.DEFAULT_NAMESPACE)
    ap.add_argument("--timeout", type=float, default=120.0, help="give up after this many seconds")
    a = ap.parse_args(argv)
    # rclpy's own handlers would shut the context down on Ctrl-C, before the running skill's cancel
    # is sent
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("mep_bt_example", namespace=a.namespace)
    tree = build_tree(node, a.skills)
    code = 1
    try:
        tree.setup(timeout=15.0)
        end = time.monotonic() + a.timeout
        try:
            while tree.root.status not in (
                py_trees.common.Status.SUCCESS,
                py_trees.common.Status.FAILURE,
            ):
                tree.tick()
                if time.monotonic() > end:
                    break
            code = 0 if tree.root.status == py_trees.common.Status.SUCCESS else 1
        except KeyboardInterrupt:
            code = 130
        # --timeout or Ctrl-C: stop (cancel) the running skill
        if tree.root.status == py_trees.common.Status.RUNNING:
            tree.root.stop(py_trees.common.Status.INVALID)
        for skill in tree.root.iterate():
            for call in getattr(skill, "cancelled", ()):
                r = call.result(10.0)
                skill.feedback_message = (
                    f"cancelled after {r.steps} step(s)" if r.cancelled else r.reply.message[:120]
                )
        print(py_trees.display.unicode_tree(tree.root, show_status=True))
        return code
    except MepError as e:
        print(f"py_trees_skill: error: {e}", file=sys.stderr)
        return 1
    finally:
        tree.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
