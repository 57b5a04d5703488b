"""Child processes of a test, each with a log file, stopped by its PID (SIGINT, then SIGKILL).

``Proc``: one command; ``Procs``: the mep nodes of one test (its own DDS domain, namespace and
folder); ``MEP``: the mep command's argv; ``node_cmd``: a node's; ``ros_env``: the environment of a
ROS process; ``stop`` / ``stop_all``: by PID. The ``procs`` and ``children`` fixtures
(test/conftest.py) stop what they started.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..conftest import domain_id
from .paths import REPO

_n = itertools.count()
#: The ``mep`` command as a child process's argv (``[*MEP, "run", ...]``), with this interpreter.
MEP = [
    sys.executable,
    "-c",
    "import sys; from mep_ros.cli import main; sys.exit(main(sys.argv[1:]))",
]


def ros_env(domain: int, **extra: str) -> dict[str, str]:
    """The environment of a ROS process a test starts: its DDS domain, LOCALHOST discovery,
    unbuffered output, this checkout first on PYTHONPATH."""
    path = os.pathsep.join(x for x in (str(REPO), os.environ.get("PYTHONPATH", "")) if x)
    return dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONUNBUFFERED="1",
        PYTHONPATH=path,
        **extra,
    )


def stop(p: subprocess.Popen, timeout: float = 15.0) -> int:
    """SIGINT (Ctrl-C) to ``p``, SIGKILL after ``timeout`` s; its exit code."""
    return stop_all([p], timeout)[0]


def stop_all(ps: Iterable[subprocess.Popen], timeout: float = 15.0) -> list[int]:
    """SIGINT to every process of ``ps`` at once, then SIGKILL to each still there after ``timeout``
    s; the exit codes, in order."""
    ps = list(ps)
    for p in ps:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in ps:
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(10)
    return [int(p.returncode) for p in ps]


class Proc:
    """One child process started by a test, its output (stdout and stderr) in ``log``."""

    def __init__(
        self, cmd: list[str], env: dict[str, str], log: Path, cwd: Path | None = None
    ) -> None:
        self.log = log
        with open(log, "wb") as fh:
            self.p = subprocess.Popen(
                cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=cwd
            )

    def text(self) -> str:
        try:
            return self.log.read_text(errors="replace")
        except OSError:
            return ""

    def stop(self, timeout: float = 20.0) -> int:
        return stop(self.p, timeout)


def node_cmd(node: str, ns: str, **params: Any) -> list[str]:
    """The command line of mep node ``node`` (a module of mep_ros.nodes) in namespace ``ns`` with
    ROS parameters."""
    cmd = [sys.executable, "-m", f"mep_ros.nodes.{node}", "--ros-args", "-r", f"__ns:={ns}"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={v}"]
    return cmd


class Procs:
    """The mep node processes of one test, on a DDS domain and namespace of their own, run in the
    test's folder, plus an in-process rclpy context for the test's callers and nodes."""

    def __init__(self, tmp: Path) -> None:
        self.domain = domain_id()
        self.ns = f"/r{uuid.uuid4().hex[:8]}"
        self.tmp = tmp
        self.env = ros_env(self.domain)
        self.procs: dict[str, subprocess.Popen] = {}
        self.started: list[subprocess.Popen] = []
        self.logs: dict[str, Path] = {}
        self.context: Any = None
        self.callers: list[Any] = []

    # ------------------------------------------------------------------ processes
    def start(self, node: str, name: str | None = None, **params: Any) -> subprocess.Popen:
        return self.start_cmd(
            name or node, [sys.executable, "-m", f"mep_ros.nodes.{node}"], **params
        )

    def start_cmd(self, name: str, cmd: list[str], **params: Any) -> subprocess.Popen:
        """Start ``cmd`` (a node's command line) in the test's namespace with ``params`` as ROS
        parameters."""
        cmd = list(cmd) + ["--ros-args", "-r", f"__ns:={self.ns}"]
        for k, v in params.items():
            cmd += ["-p", f"{k}:={v}"]
        log = self.tmp / f"{name}.{next(_n)}.log"
        self.logs[name] = log
        # in the test's directory: the nodes' default allowed_dirs (the working directory) is the
        # test's own
        p = Proc(cmd, self.env, log, cwd=self.tmp).p
        self.procs[name] = p
        self.started.append(
            p
        )  # a later start under the same name must not hide this one from close()
        return p

    def log(self, name: str) -> str:
        try:
            return self.logs[name].read_text(errors="replace")
        except OSError:
            return ""

    def kill9(self, name: str) -> None:
        p = self.procs[name]
        p.send_signal(signal.SIGKILL)
        p.wait(10)

    def stop(self, name: str, timeout: float = 15.0) -> int:
        return stop(self.procs[name], timeout)

    # ------------------------------------------------------------------ ROS side
    def caller(self) -> Any:
        import rclpy

        from mep_ros.client import ServiceCaller

        if self.context is None:
            self.context = rclpy.Context()
            rclpy.init(context=self.context, args=[], domain_id=self.domain)
        c = ServiceCaller(context=self.context, name=f"rel_caller_{next(_n)}", namespace=self.ns)
        self.callers.append(c)
        return c

    def node(self, name: str = "rel_test") -> Any:
        """A plain node in the test's context (for publishers/subscribers)."""
        import rclpy

        self.caller()  # makes the context
        return rclpy.create_node(
            f"{name}_{next(_n)}",
            context=self.context,
            namespace=self.ns,
            start_parameter_services=False,
            enable_rosout=False,
        )

    def close(self) -> None:
        for c in self.callers:
            c.close()
        for name in list(self.procs):
            try:
                self.stop(name, timeout=10.0)
            except Exception:
                pass
        for p in self.started:  # replaced under their name: stopped by PID too
            if p.poll() is None:
                p.kill()
                p.wait(5)
        if self.context is not None:
            import rclpy

            rclpy.try_shutdown(context=self.context)
