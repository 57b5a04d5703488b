"""Node processes of a run: start them in their own sessions, watch them, stop them in order, name
the dead."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mep_ros.core.errors import MepError
from mep_ros.ros.process.domain import env_domain_id

NODES = ("recorder", "world_sim", "skill_server", "goal_executor")
RESTARTABLE = ("skill_server", "recorder")


class ChildDied(MepError):
    """A node process exited while the run needed it."""


def pick_domain_id() -> int:
    """The run's DDS domain: ``$ROS_DOMAIN_ID`` when set (honoured for every id 0..232), else ``10 +
    pid % 90``.

    Raises:
        ConfigError: ``ROS_DOMAIN_ID`` is set but not an integer 0..232; it is never silently
        replaced.
    """
    env = env_domain_id("; unset it or use --domain-id")
    return 10 + os.getpid() % 90 if env is None else env


def config_file(node: str) -> Path | None:
    """The packaged ``config/<node>.yaml`` (source checkout, pip or colcon install)."""
    from mep_ros.core.world_file import data_dirs

    for d in data_dirs("config"):
        p = d / f"{node}.yaml"
        if p.is_file():
            return p
    return None


def tail(path: Path, lines: int = 15) -> str:
    """The last ``lines`` lines of a log file."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - 16384))
            text = f.read().decode("utf-8", "replace")
    except OSError:
        return "(no log)"
    return "\n".join(text.splitlines()[-lines:])


def sigterm_as_interrupt() -> Any:
    """SIGTERM stops a run like Ctrl-C (the children are in their own sessions and would outlive it
    otherwise).

    Returns the previous handler (None when not on the main thread, where signals cannot be set).
    """
    if threading.current_thread() is not threading.main_thread():
        return None

    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, on_term)


@dataclass
class Child:
    """One node process."""

    name: str
    cmd: list[str]
    log: Path
    proc: subprocess.Popen | None = None
    restarts: int = 0
    _fh: Any = None

    def start(self, env: dict[str, str]) -> None:
        self._fh = open(self.log, "ab")
        self._fh.write(f"\n=== start {time.strftime('%H:%M:%S')}: {' '.join(self.cmd)}\n".encode())
        self._fh.flush()
        self.proc = subprocess.Popen(
            self.cmd,
            env=env,
            stdout=self._fh,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def status(self) -> str:
        rc = self.proc.returncode if self.proc else None
        if rc is None:
            return "running"
        if rc < 0:
            try:
                return f"killed by signal {signal.Signals(-rc).name}"
            except ValueError:
                return f"killed by signal {-rc}"
        return f"exit code {rc}"

    def stop(self, sigint_timeout: float = 8.0, sigterm_timeout: float = 4.0) -> str:
        """SIGINT, then SIGTERM, then SIGKILL (each after a timeout). Returns how it ended."""
        p = self.proc
        how = "not started"
        if p is not None:
            how = "already exited"
            for sig, wait in (
                (signal.SIGINT, sigint_timeout),
                (signal.SIGTERM, sigterm_timeout),
                (signal.SIGKILL, 5.0),
            ):
                if p.poll() is not None:
                    break
                try:
                    p.send_signal(sig)
                except ProcessLookupError:
                    break
                try:
                    p.wait(timeout=wait)
                    how = f"stopped by {sig.name}"
                except subprocess.TimeoutExpired:
                    how = f"did not stop on {sig.name}"
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        return how
