"""What a run is asked to do (:class:`Options`, plain data, never changed by the orchestrator) and
its output folder rule."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mep_msgs_py import names
from mep_ros.core.errors import ConfigError

#: The default training budget of ``mep run`` / ``mep serve``: until learned, at most this many
#: steps.
DEFAULT_TRAIN_CAP = 5000


@dataclass(frozen=True)
class Options:
    """What ``mep run`` / ``mep serve`` was asked to do (``mep_ros.cli.options`` builds it from the
    command line)."""

    world: str = "mining"
    train_steps: int = DEFAULT_TRAIN_CAP
    until_learned: bool = (
        False  #: train until learned (the skill server's until_learned), train_steps the cap
    )
    episodes: int = 10
    seed: int = 0
    namespace: str = names.DEFAULT_NAMESPACE
    out: str | None = None
    record: bool = True
    restart: bool = False
    goal: str = ""
    max_steps: int = 0
    domain_id: int | None = None
    discovery: str = "LOCALHOST"
    ready_timeout: float = 60.0
    train_timeout: float = 900.0
    episode_timeout: float = 300.0
    params: list[str] = field(default_factory=list)
    plot: bool = True
    quiet: bool = False
    serve: bool = False
    library: str | None = None
    robot: str = (
        ""  #: a robot file: the robot (its ``start`` command) and robot_bridge instead of world_sim
    )
    report: bool = (
        False  #: write report.html at the end (the command line's default; read from the bag: ~1 s)
    )
    view: bool = (
        False  #: serve the live view (the run's report, updated while it runs) on 127.0.0.1
    )
    view_port: int = 0  #: the live view's port (0: a free one)


def check_out_dir(path: Path, attach: bool = False) -> None:
    """A run's output folder is new or empty; an attached run's may hold its nodes' files, not an
    earlier result.

    Raises:
        ConfigError: naming ``--out``, the folder and why it cannot be used.
    """
    if not path.exists():
        return
    if not attach:
        if not path.is_dir() or any(path.iterdir()):
            raise ConfigError(f"--out {path}: exists and is not an empty directory")
    elif not path.is_dir():
        raise ConfigError(f"--out {path}: exists and is not a directory")
    elif (path / "results.json").exists():
        raise ConfigError(f"--out {path}: holds the results.json of an earlier run")
