#!/usr/bin/env python3
"""Tick a BehaviorTree.CPP v4 tree of learned skills (exported by ``mep library export --bt``, or
hand-written) on a system.

The tree is ticked by real BehaviorTree.CPP (``behaviortreepy``); its skill nodes are
:class:`mep_ros.client.behavior_tree.SkillNodes`: each node sends an ``ExecuteSkill`` goal when it
starts, polls it while running, and cancels it when the tree halts it (a ``Timeout``, a reactive
node, ``--timeout``, Ctrl-C or SIGTERM). A tree without a TreeNodesModel may use every skill the
server offers, as node IDs. Exit code: 0 when the tree ends SUCCESS, 1 when it fails or is halted
by ``--timeout``, 130 / 143 when halted by SIGINT / SIGTERM.

Run against a ready system (``mep serve`` in another terminal prints the namespace and domain)::

    mep library export lib.json --world mining --bt tree.xml
    ROS_DOMAIN_ID=<id> python examples/bt_skill.py tree.xml --namespace /mep
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import rclpy
from rclpy.signals import SignalHandlerOptions

from mep_msgs_py import names
from mep_ros.client import SkillClient
from mep_ros.client.behavior_tree import SkillNodes, load_tree
from mep_ros.core.errors import MepError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "tree",
        help="a BTCPP_format=\"4\" tree file (e.g. written by 'mep library export LIB --bt FILE')",
    )
    ap.add_argument("--namespace", default=names.DEFAULT_NAMESPACE)
    ap.add_argument(
        "--timeout", type=float, default=300.0, help="halt the tree after this many seconds"
    )
    a = ap.parse_args(argv)
    # rclpy's own handlers would shut the context down on Ctrl-C, before the halted skills' cancels
    # are sent
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("mep_bt_cpp_example", namespace=a.namespace)
    client = SkillClient(node)
    runner = None
    caught: list[int] = []
    try:
        if not client.wait_ready(15.0):
            raise MepError("the skill server is not available after 15 s")
        import behaviortreepy as bt

        skill_nodes = SkillNodes(client, tick_wait=0.05)
        runner = load_tree(Path(a.tree).read_text(encoding="utf-8"), skill_nodes)

        def on_signal(signum: int, _frame: object) -> None:
            caught.append(signum)
            runner.halt()  # cancels the running skills

        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, on_signal)
        status = runner.run(timeout=a.timeout)
        halted = runner.halted
        settled = runner.close()  # waits for the cancelled skills' results
        for run in skill_nodes.runs:
            r = run.result
            how = (
                ""
                if r is None
                else f" ({r.steps} step{'' if r.steps == 1 else 's'}: {r.reply.message[:80]})"
            )
            print(f"{run.skill}: {run.outcome or 'running'}{how}")
        if not settled:
            print("bt_skill: a cancelled skill's result did not come within 10 s", file=sys.stderr)
        if halted:
            why = signal.Signals(caught[0]).name if caught else f"--timeout {a.timeout:g} s"
            print(f"tree: halted ({why})")
            return 128 + caught[0] if caught else 1
        print(f"tree: {status.name}")
        return 0 if status == bt.NodeStatus.SUCCESS else 1
    except (MepError, OSError) as e:
        print(f"bt_skill: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # before the tree's handlers are in place
        return 130
    finally:
        if runner is not None:
            runner.halt()
        client.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
