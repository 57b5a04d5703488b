#!/usr/bin/env python3
"""Tick a BehaviorTree.CPP v4 tree of learned skills (``mep library export --bt``) against a running system.

The tree is ticked by real BehaviorTree.CPP (``behaviortreepy``); its skill nodes are
:class:`mep_ros.behavior_tree.SkillNodes`: each node sends an ``ExecuteSkill`` goal when it
starts, polls it while running, and cancels it when the tree halts it (Ctrl-C halts the tree).

Run against a ready system (``mep serve`` in another terminal prints the namespace and domain)::

    mep library export lib.json --world mining --bt tree.xml
    ROS_DOMAIN_ID=<id> python examples/bt_skill.py tree.xml --namespace /mep
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import rclpy

from mep_msgs_py import names
from mep_ros.behavior_tree import SkillNodes, load_tree
from mep_ros.client import SkillClient
from mep_ros.core.errors import MepError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tree", help="tree file written by 'mep library export LIB --bt FILE'")
    ap.add_argument("--namespace", default=names.DEFAULT_NAMESPACE)
    ap.add_argument("--timeout", type=float, default=300.0, help="halt the tree after this many seconds")
    a = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node("mep_bt_cpp_example", namespace=a.namespace)
    client = SkillClient(node)
    try:
        if not client.wait_ready(15.0):
            raise MepError("the skill server is not available after 15 s")
        import behaviortreepy as bt

        skill_nodes = SkillNodes(client, tick_wait=0.05)
        tree = load_tree(Path(a.tree).read_text(encoding="utf-8"), skill_nodes)
        end = time.monotonic() + a.timeout
        status = tree.tick_once()
        try:
            while status == bt.NodeStatus.RUNNING and time.monotonic() < end:
                status = tree.tick_once()
        finally:
            if status == bt.NodeStatus.RUNNING:
                tree.halt_tree()  # cancels the running skill
        for run in skill_nodes.runs:
            steps = run.result.steps if run.result is not None else "-"
            print(f"{run.skill}: {run.outcome or 'running'} ({steps} steps)")
        print(f"tree: {status.name}")
        return 0 if status == bt.NodeStatus.SUCCESS else 1
    except (MepError, OSError) as e:
        print(f"bt_skill: error: {e}", file=sys.stderr)
        return 1
    finally:
        client.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
