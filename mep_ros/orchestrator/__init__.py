"""The orchestrator behind ``mep run`` and ``mep serve``: the ROS 2 system as processes, no launch files.

:mod:`.supervision` starts, watches and stops the node processes; :mod:`.session` is one run
(ready, train, evaluate or serve); :mod:`.report` writes the table, results.json and the picture.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence

from mep_msgs_py import names
from mep_ros.core.errors import ConfigError, MepError

from .session import Options, Session
from .supervision import ChildDied, pick_domain_id

__all__ = ["Options", "Session", "ChildDied", "pick_domain_id", "add_arguments", "options_from_args",
           "main"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``mep run`` / ``scripts/orchestrate.py``."""
    p.add_argument("--world", default="mining", help="built-in world or world file (default mining)")
    p.add_argument("--train-steps", type=int, default=5000, help="primitive steps of training (default 5000)")
    p.add_argument("--episodes", type=int, default=10, help="evaluation episodes (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of world noise and learner (default 0)")
    p.add_argument("--namespace", default=names.DEFAULT_NAMESPACE, help="ROS namespace (default /mep)")
    p.add_argument("--out", help="output directory (default runs/<timestamp>)")
    p.add_argument("--no-record", action="store_true", help="do not start the recorder")
    p.add_argument("--restart", action="store_true", help="restart skill_server/recorder when they die")
    p.add_argument("--goal", default="", help="goal feature=0|1[,...] (default: the world's test goal)")
    p.add_argument("--max-steps", type=int, default=0, help="step budget per episode (default: episode length)")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID or 10 + pid %% 90)")
    p.add_argument("--subnet", action="store_true", help="let DDS discover beyond this machine (default LOCALHOST)")
    p.add_argument("--ready-timeout", type=float, default=60.0, help="seconds to wait for the nodes (default 60)")
    p.add_argument("-p", "--param", action="append", default=[], metavar="NODE:NAME:=VALUE",
                   help="extra node parameter, e.g. skill_server:gamma:=0.3 (repeatable)")
    p.add_argument("--no-plot", action="store_true", help="skip results.png")


def add_serve_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``mep serve`` (those of ``mep run`` without the evaluation, plus ``--library``)."""
    add_arguments(p)
    p.add_argument("--library", help="a library file to serve (copied into the run directory; with --train-steps 0 "
                                     "it is served as it is)")
    p.set_defaults(episodes=0)


def options_from_args(a: argparse.Namespace, serve: bool = False) -> Options:
    if a.domain_id is not None and not 0 <= a.domain_id <= 101:
        raise ConfigError(f"--domain-id {a.domain_id}: expected 0..101")
    return Options(world=a.world, train_steps=a.train_steps, episodes=a.episodes, seed=a.seed,
                   namespace=a.namespace, out=a.out, record=not a.no_record, restart=a.restart, goal=a.goal,
                   max_steps=a.max_steps, domain_id=a.domain_id, discovery="SUBNET" if a.subnet else "LOCALHOST",
                   ready_timeout=a.ready_timeout, params=list(a.param), plot=not a.no_plot and not serve,
                   serve=serve, library=getattr(a, "library", None))


def main(argv: Sequence[str] | None = None) -> int:
    """``scripts/orchestrate.py`` entry point."""
    p = argparse.ArgumentParser(prog="orchestrate", description=__doc__.split("\n\n")[0])
    add_arguments(p)
    a = p.parse_args(argv)
    try:
        return Session(options_from_args(a)).run()
    except MepError as e:
        print(f"orchestrate: error: {e}", file=sys.stderr)
        return 1
