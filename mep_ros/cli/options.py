"""The command line of ``mep run`` / ``mep serve``: its options, their argparse types, and the
``Options`` they make."""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from mep_msgs_py import names
from mep_ros.core.errors import MepError
from mep_ros.orchestrator.options import DEFAULT_TRAIN_CAP, Options
from mep_ros.ros.process.domain import MAX_DOMAIN_ID, check_domain_id


def out_dir(value: str) -> str:
    """``--out``: a directory that is empty or can be created (checked by creating and removing a
    probe in it).

    Raises:
        argparse.ArgumentTypeError: naming the path and the reason (argparse prints it on one line,
        exit 2).
    """
    if not value:
        return value  # the default, runs/<timestamp>
    path = Path(value)
    try:
        if path.exists():
            if not path.is_dir():
                raise argparse.ArgumentTypeError(f"{value}: exists and is not a directory")
            if any(path.iterdir()):
                raise argparse.ArgumentTypeError(f"{value}: exists and is not empty")
        parent = path
        while (
            not parent.exists()
        ):  # the nearest existing folder, where the first new one would be created
            parent = parent.parent
        if not parent.is_dir():
            raise argparse.ArgumentTypeError(f"{value}: {parent} is not a directory")
    except OSError as e:
        raise argparse.ArgumentTypeError(f"{value}: cannot use it: {e.strerror}") from None
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".mep-out-probe-", dir=parent))
    except OSError as e:
        raise argparse.ArgumentTypeError(
            f"{value}: cannot create a directory in {parent}: {e.strerror}"
        ) from None
    return value


def train_steps_arg(value: str) -> tuple[int | None, bool]:
    """``--train-steps``: an integer >= 0, ``auto`` or ``auto:CAP`` -> (steps or None, until
    learned)."""
    from mep_ros.core.learner.stopping import parse_budget

    try:
        return parse_budget(value, "--train-steps")
    except MepError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def port_arg(value: str) -> int:
    """``--view-port``: an integer 0..65535 (0: a free port)."""
    try:
        port = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port 0..65535, got {value[:40]!r}") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port 0..65535, got {port}")
    return port


def add_arguments(p: argparse.ArgumentParser, *, attach: bool = False) -> None:
    """The options of ``mep run`` (``attach``: those of ``mep attach``, which starts no node:
    ``--out`` is required and may hold the nodes' own files; no ``--restart`` or ``--library``)."""
    p.add_argument(
        "--world", default="mining", help="built-in world or world file (default mining)"
    )
    p.add_argument(
        "--robot",
        default="",
        metavar="FILE",
        help="a robot file (docs/robot.md): start its robot and robot_bridge instead of world_sim; "
        "its training budget and episodes are the defaults",
    )
    p.add_argument(
        "--train-steps",
        type=train_steps_arg,
        default=None,
        help="primitive steps of training: N, or 'auto' / 'auto:CAP' = until learned "
        "(MepConfig.until_learned), "
        f"at most CAP steps (default {DEFAULT_TRAIN_CAP}, or the robot file's steps); default: "
        f"auto, "
        "or the robot file's budget",
    )
    p.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="evaluation episodes (default 10, or the robot file's)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of world noise and learner (default 0)"
    )
    p.add_argument(
        "--namespace", default=names.DEFAULT_NAMESPACE, help="ROS namespace (default /mep)"
    )
    if attach:
        p.add_argument(
            "--out",
            required=True,
            metavar="DIR",
            help="the run folder the nodes were given (their library.json and bag) and where "
            "results.json "
            "goes; it may hold the nodes' logs, not an earlier results.json",
        )
        p.add_argument("--no-record", action="store_true", help="the nodes run without a recorder")
    else:
        p.add_argument(
            "--out", type=out_dir, help="output directory, empty or new (default runs/<timestamp>)"
        )
        p.add_argument("--no-record", action="store_true", help="do not start the recorder")
        p.add_argument(
            "--restart", action="store_true", help="restart skill_server/recorder when they die"
        )
    p.add_argument(
        "--goal", default="", help="goal feature=0|1[,...] (default: the world's test goal)"
    )
    p.add_argument(
        "--max-steps", type=int, default=0, help="step budget per episode (default: episode length)"
    )
    p.add_argument(
        "--domain-id",
        type=int,
        help=f"ROS_DOMAIN_ID, 0..{MAX_DOMAIN_ID} (default: $ROS_DOMAIN_ID, else 10 + pid %% 90)",
    )
    p.add_argument(
        "--subnet",
        action="store_true",
        help="let DDS discover beyond this machine (default LOCALHOST)",
    )
    p.add_argument(
        "--ready-timeout",
        type=float,
        default=60.0,
        help="seconds to wait for the nodes (default 60)",
    )
    p.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="NODE:NAME:=VALUE",
        help="extra node parameter, e.g. skill_server:gamma:=0.3 (repeatable)",
    )
    p.add_argument("--no-plot", action="store_true", help="skip results.png")
    if attach:
        return
    p.add_argument(
        "--library",
        help="a library file to start from (copied into the run directory; with "
        "--train-steps 0 it is evaluated or served as it is)",
    )
    p.add_argument(
        "--no-report",
        action="store_true",
        help="do not write report.html (mep report DIR writes it later)",
    )
    p.add_argument(
        "--view",
        action="store_true",
        help="serve the live view (the run's report, updated while it trains and executes) on "
        "127.0.0.1 "
        "and print its URL; see docs/report.md",
    )
    p.add_argument(
        "--view-port",
        type=port_arg,
        default=0,
        metavar="PORT",
        help="the live view's port on 127.0.0.1, 0..65535 (default 0: a free one)",
    )


def add_serve_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``mep serve`` (those of ``mep run``, no evaluation episodes by default)."""
    add_arguments(p)
    p.set_defaults(episodes=0)


def options_from_args(a: argparse.Namespace, serve: bool = False) -> Options:
    """The :class:`Options` of parsed ``mep run`` / ``mep serve`` arguments: the training budget and
    episodes from the options, else the robot file's, else until learned (at most
    :data:`DEFAULT_TRAIN_CAP` steps) and 10.

    Raises:
        ConfigError: ``--domain-id`` outside 0..232, or a robot file that does not load.
    """
    if a.domain_id is not None:
        check_domain_id(a.domain_id)
    (steps, until), episodes = a.train_steps or (None, False), a.episodes
    if a.robot:
        from mep_ros.core.robot_file import load_robot

        training = load_robot(a.robot).training
        until = until or (a.train_steps is None and training.until_learned)
        steps = training.steps if steps is None else steps
        episodes = training.episodes if episodes is None else episodes
    if steps is None and not a.robot:
        until = True  # the default budget: until learned, at most DEFAULT_TRAIN_CAP steps
    steps = DEFAULT_TRAIN_CAP if steps is None else steps
    episodes = 10 if episodes is None else episodes
    return Options(
        world=a.world,
        train_steps=steps,
        until_learned=until,
        episodes=episodes,
        seed=a.seed,
        robot=a.robot,
        namespace=a.namespace,
        out=a.out,
        record=not a.no_record,
        restart=getattr(a, "restart", False),
        goal=a.goal,
        max_steps=a.max_steps,
        domain_id=a.domain_id,
        discovery="SUBNET" if a.subnet else "LOCALHOST",
        ready_timeout=a.ready_timeout,
        params=list(a.param),
        plot=not a.no_plot and not serve,
        serve=serve,
        library=getattr(a, "library", None),
        report=not getattr(a, "no_report", True),
        view=getattr(a, "view", False),
        view_port=getattr(a, "view_port", 0),
    )
