"""``mep run``: the orchestrated ROS 2 run (start the nodes, train, evaluate, record, report)."""

from __future__ import annotations

import argparse

from .. import orchestrator


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep run``."""
    p = sub.add_parser("run", help="start the ROS 2 nodes, train, evaluate, record a bag, report",
                       description=orchestrator.__doc__.split("\n\n")[0])
    orchestrator.add_arguments(p)
    p.set_defaults(func=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    return orchestrator.Orchestrator(orchestrator.options_from_args(args)).run()
