"""``mep run`` and ``mep serve``: the orchestrated ROS 2 system (start the nodes, train, evaluate or
serve, report)."""

from __future__ import annotations

import argparse

from .. import orchestrator
from ..core.errors import ConfigError
from .options import add_arguments, add_serve_arguments, options_from_args


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep run`` and ``mep serve``."""
    p = sub.add_parser(
        "run",
        help="start the ROS 2 nodes, train, evaluate, record a bag, report",
        description=orchestrator.__doc__.split("\n\n")[0],
    )
    add_arguments(p)
    p.add_argument(
        "--robots",
        type=int,
        default=1,
        help="a fleet of N robots under /robot1../robotN that train in parallel (the "
        "--train-steps split "
        "across them) and learn from each other's transitions; see docs/fleet.md (default 1)",
    )
    p.set_defaults(func=cmd_run)
    s = sub.add_parser(
        "serve",
        help="start the ROS 2 nodes, train (or load a library), keep the skills up until Ctrl-C",
        description="Start world_sim, skill_server, goal_executor and recorder, train for "
        "--train-steps (0 = only serve the --library), reset the world, print the "
        "action and service names a task stack calls, and serve until Ctrl-C.",
    )
    add_serve_arguments(s)
    s.set_defaults(func=cmd_serve)


def cmd_run(args: argparse.Namespace) -> int:
    if args.robots != 1:
        if args.view:
            raise ConfigError(
                f"--view: serves one robot's run, not a fleet of --robots {args.robots}"
            )
        return orchestrator.Fleet(options_from_args(args), args.robots).run()
    return orchestrator.Session(options_from_args(args)).run()


def cmd_serve(args: argparse.Namespace) -> int:
    return orchestrator.Session(options_from_args(args, serve=True)).run()
