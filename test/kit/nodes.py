"""Node processes of one test (``Procs``) and the calls tests make to them: list, act, execute, wait for the server.

The ``procs`` fixture (test/conftest.py) gives each test a ``Procs``: its own DDS domain, namespace and folder;
every process it started is stopped by its PID at the end.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path
from typing import Any

from ..conftest import REPO, domain_id, wait_until

__all__ = ["REPO", "Procs", "act", "execute", "skill_list", "wait_server"]

_n = itertools.count()


class Procs:
    """Node processes of one test plus an in-process caller context."""

    def __init__(self, tmp: Path) -> None:
        self.domain = domain_id()
        self.ns = f"/r{uuid.uuid4().hex[:8]}"
        self.tmp = tmp
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                        PYTHONUNBUFFERED="1",
                        PYTHONPATH=os.pathsep.join(x for x in (str(REPO), os.environ.get("PYTHONPATH", "")) if x))
        self.procs: dict[str, subprocess.Popen] = {}
        self.started: list[subprocess.Popen] = []
        self.logs: dict[str, Path] = {}
        self.context: Any = None
        self.callers: list[Any] = []

    # ------------------------------------------------------------------ processes
    def start(self, node: str, name: str | None = None, **params: Any) -> subprocess.Popen:
        return self.start_cmd(name or node, [sys.executable, "-m", f"mep_ros.nodes.{node}"], **params)

    def start_cmd(self, name: str, cmd: list[str], **params: Any) -> subprocess.Popen:
        """Start ``cmd`` (a node's command line) in the test's namespace with ``params`` as ROS parameters."""
        cmd = list(cmd) + ["--ros-args", "-r", f"__ns:={self.ns}"]
        for k, v in params.items():
            cmd += ["-p", f"{k}:={v}"]
        log = self.tmp / f"{name}.{next(_n)}.log"
        self.logs[name] = log
        fh = open(log, "wb")
        # in the test's directory: the nodes' default allowed_dirs (the working directory) is the test's own
        p = subprocess.Popen(cmd, env=self.env, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             cwd=self.tmp)
        fh.close()
        self.procs[name] = p
        self.started.append(p)  # a later start under the same name must not hide this one from close()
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
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        return p.returncode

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
        return rclpy.create_node(f"{name}_{next(_n)}", context=self.context, namespace=self.ns,
                                 start_parameter_services=False, enable_rosout=False)

    def close(self) -> None:
        for c in self.callers:
            c.close()
        for name in list(self.procs):
            try:
                self.stop(name, timeout=10.0)
            except Exception:  # noqa: BLE001
                pass
        for p in self.started:  # replaced under their name: stopped by PID too
            if p.poll() is None:
                p.kill()
                p.wait(5)
        if self.context is not None:
            import rclpy

            rclpy.try_shutdown(context=self.context)


def skill_list(c: Any, timeout: float = 5.0, discovery_timeout: float | None = None) -> Any:
    """The skill server's ``SkillList`` (``mep_msgs/msg/SkillList``) through ``skill_server/list``."""
    from mep_msgs.srv import ListSkills
    from mep_msgs_py import names

    return c.call(ListSkills, names.SKILL_SERVER_LIST, timeout=timeout, discovery_timeout=discovery_timeout).list


def wait_server(c: Any, timeout: float = 60.0) -> Any:
    """Wait until the skill server answers list with a connected world; returns the SkillList."""
    from mep_ros.core.errors import CommunicationError

    def ready() -> Any:
        try:
            m = skill_list(c, timeout=2.0, discovery_timeout=1.0)
        except CommunicationError:
            return None
        return m if m.world else None
    return wait_until(ready, timeout, "skill_server connected to the world", step=0.1)


def act(c: Any, action: str, timeout: float = 5.0) -> Any:
    """``world/act`` with ``action``; the Act response (``reply`` and ``transition``)."""
    from mep_msgs.srv import Act
    from mep_msgs_py import names

    return c.call(Act, names.WORLD_ACT, Act.Request(action=action), timeout=timeout)


def execute(c: Any, skill: str, budget: int = 0, timeout: float = 30.0) -> Any:
    """``skill_server/execute`` of ``skill``; the typed SkillResult."""
    from mep_msgs.srv import Execute
    from mep_msgs_py import names

    return c.call(Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill=skill, budget=budget),
                  timeout=timeout).result
