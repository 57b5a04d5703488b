"""``mep attach``: train, evaluate and report with nodes started elsewhere (other hosts,
containers), starting none.

``mep attach --commands --out DIR ...`` prints the command line of every node a run with those
options needs (start each where it should run); ``mep attach --out DIR ...`` with the same options
then waits for them, trains, evaluates and writes ``DIR/results.json`` as ``mep run`` does, and
leaves the nodes running. The domain and discovery come from the options or the environment, as for
``mep run``.
"""

from __future__ import annotations

import argparse
import shlex

from .. import orchestrator
from .options import add_arguments, options_from_args


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mep attach``."""
    p = sub.add_parser(
        "attach",
        help="train, evaluate and report with nodes started elsewhere (starts none)",
        description=__doc__.split("\n\n", 1)[1].replace("``", "'"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_arguments(p, attach=True)
    p.add_argument(
        "--robots",
        type=int,
        default=1,
        help="a fleet of N robots under /robot1../robotN, as 'mep run --robots N' (default 1)",
    )
    p.add_argument(
        "--commands",
        action="store_true",
        help="print the command line of every node these options need, one per line as "
        "'NAME: COMMAND' (a fleet: '# robotK' before each robot's), and exit; nothing is created",
    )
    p.set_defaults(func=cmd_attach)


def cmd_attach(args: argparse.Namespace) -> int:
    opts = options_from_args(args)
    if args.commands:
        fleet = orchestrator.fleet_node_commands(opts, args.robots) if args.robots != 1 else None
        for k, cmds in enumerate(fleet or [orchestrator.node_commands(opts)], start=1):
            if fleet:
                print(f"# robot{k}")
            for name, cmd in cmds.items():
                print(f"{name}: {shlex.join(cmd)}")
        return 0
    if args.robots != 1:
        return orchestrator.Fleet(opts, args.robots, attach=True).run()
    return orchestrator.Session(opts, attach=True).run()
