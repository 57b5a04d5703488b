"""What a run will start, decided before anything starts: its namespace, folder, world or robot, and
every node's command line.

:func:`make_plan` checks the options (the world or robot file loads, the namespace is valid) and
creates nothing; :meth:`Plan.commands` gives the command line of every node in start order, the
same lines ``mep run`` starts, so nodes can be started on other hosts (:func:`node_commands`).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mep_ros.core.errors import ConfigError

from .options import Options
from .supervision import config_file


@dataclass(frozen=True)
class Plan:
    """A checked run: the options, the namespace (``/mep``), the run folder, the world's name, the
    robot (or None)."""

    options: Options
    namespace: str
    directory: Path
    world: str
    robot: Any = None  #: the robot file's RobotSpec

    @property
    def world_node(self) -> str:
        return "robot_bridge" if self.robot else "world_sim"

    @property
    def bag(self) -> Path:
        return self.directory / "bag"

    @property
    def library(self) -> Path:
        return self.directory / "library.json"

    @property
    def nodes(self) -> tuple[str, ...]:
        """The nodes of the run in start order (the recorder first, so it records from the first
        step)."""
        recorder = ("recorder",) if self.options.record else ()
        robot = ("robot",) if self.robot and self.robot.start else ()
        return (*recorder, *robot, self.world_node, "skill_server", "goal_executor")

    def commands(self) -> dict[str, list[str]]:
        """The command line of every node of :attr:`nodes`, in start order."""
        return {name: self.command(name) for name in self.nodes}

    def command(self, name: str, bag: Path | None = None) -> list[str]:
        """The command line of node ``name``; ``bag``: the recorder's bag when not :attr:`bag` (a
        restarted recorder)."""
        o = self.options
        if name == "robot":  # the robot file's own start command, in our namespace
            from mep_ros.core.robot_file import start_command

            return start_command(self.robot) + ["--ros-args", "-r", f"__ns:={self.namespace}"]
        cmd = [
            sys.executable,
            "-m",
            f"mep_ros.nodes.{name}",
            "--ros-args",
            "-r",
            f"__ns:={self.namespace}",
        ]
        cfg = config_file(name)
        if cfg is not None:
            cmd += ["--params-file", str(cfg)]
        p = self.node_params(name, bag)
        for extra in o.params:  # node:name:=value
            node, _, rest = extra.partition(":")
            if node == name and rest:
                p.append(rest)
        for item in p:
            cmd += ["-p", item]
        return cmd

    def node_params(self, name: str, bag: Path | None = None) -> list[str]:
        """The ``name:=value`` parameters the run gives node ``name`` (before ``-p node:...``)."""
        o = self.options
        if name == "world_sim":
            return [f"world:={o.world}", f"seed:={o.seed}"]
        if name == "robot_bridge":
            return [f"config:={Path(o.robot).resolve()}"]
        if name == "skill_server":
            p = [
                f"seed:={o.seed}",
                f"library_path:={self.library}",
                f"allowed_dirs:={self.directory.resolve()}",
            ]
            if self.robot and self.robot.training.variant:
                p += [f"variant:={self.robot.training.variant}"]
            if o.train_steps:
                p += [f"train_steps:={o.train_steps}"]
            if o.until_learned:
                p += ["until_learned:=true"]
            if self.robot and self.robot.training.minutes:  # a stop rule of the training itself
                p += [f"train_seconds:={float(self.robot.training.minutes * 60.0)!r}"]
            return p
        if name == "goal_executor":
            return ([f"goal:={o.goal}"] if o.goal else []) + (
                [f"max_steps:={o.max_steps}"] if o.max_steps else []
            )
        if name == "recorder":
            p = [f"bag_path:={bag or self.bag}", f"allowed_dirs:={self.directory.resolve()}"]
            if bag is not None:  # a restarted recorder: on from where the world's history starts
                p += ["fill_from_oldest:=true"]
            outside = [t for t, _ in self.robot.topics() if t.startswith("/")] if self.robot else []
            if outside:  # the robot's own topics outside our namespace, next to ours
                p += [f"extra_topics:={','.join(outside)}"]
            return p
        return []


def make_plan(opts: Options) -> Plan:
    """Check ``opts`` and decide the run (``out`` unset: ``runs/<timestamp>``); nothing is created
    or started.

    Raises:
        ConfigError: a negative budget, a world or robot file that does not load, a bad namespace.
    """
    if opts.train_steps < 0 or opts.episodes < 0:
        raise ConfigError("--train-steps and --episodes must be >= 0")
    robot = None
    if opts.robot:  # fail fast: the robot file and its types, before starting anything
        from mep_ros.core.robot_file import load_robot
        from mep_ros.ros.robot.resolve import resolve

        robot = resolve(load_robot(opts.robot)).spec
    else:
        from mep_ros.core.world_file import load_world

        load_world(opts.world)  # fail fast with the loader's message, before starting anything
    ns = opts.namespace if opts.namespace.startswith("/") else "/" + opts.namespace
    if not all(
        t and (t[0].isalpha() or t[0] == "_") and t.replace("_", "a").isalnum()
        for t in ns.strip("/").split("/")
    ):
        raise ConfigError(f"--namespace {opts.namespace!r} is not a valid ROS namespace")
    directory = Path(opts.out) if opts.out else Path("runs") / time.strftime("%Y%m%d_%H%M%S")
    return Plan(opts, ns.rstrip("/") or "/", directory, robot.name if robot else opts.world, robot)


def node_commands(opts: Options) -> dict[str, list[str]]:
    """The command line of every node a session with ``opts`` would start, in start order, by node
    name.

    For starting the nodes elsewhere (another host, a container) and then driving them with
    ``Session(opts, attach=True)``: the nodes write their library and bag under ``opts.out``, which
    must therefore be set. Nothing is created.

    Raises:
        ConfigError: ``opts.out`` is unset, or as :func:`make_plan`.
    """
    if not opts.out:
        raise ConfigError(
            "node_commands: Options.out must name the run folder (the nodes' library and bag go "
            "there)"
        )
    return make_plan(opts).commands()
