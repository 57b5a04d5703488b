"""Fault-injection fixtures: real node processes in a per-test DDS domain (60-79) and namespace.

Same conventions as ``test/system``: children get ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and are started with ``sys.executable``; the test
talks to them through :class:`mep_ros.client.ServiceCaller` in a private rclpy Context of the same
domain. Every process started here is stopped (SIGINT, then SIGKILL) by PID at the end.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Any, Callable

import pytest

rclpy = pytest.importorskip("rclpy")

_n = itertools.count()


def domain_id() -> int:
    """A per-test ROS_DOMAIN_ID in 60..79 (this task's range)."""
    return 60 + (os.getpid() + next(_n)) % 20


def wait_until(cond: Callable[[], Any], timeout: float, step: float = 0.05, what: str = "condition") -> Any:
    """Poll ``cond`` until truthy (returned) or fail the test after ``timeout`` s."""
    end = time.monotonic() + timeout
    while True:
        v = cond()
        if v:
            return v
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(step)


class Procs:
    """Node processes of one test plus an in-process caller context."""

    def __init__(self, tmp: Path) -> None:
        self.domain = domain_id()
        self.ns = f"/r{uuid.uuid4().hex[:8]}"
        self.tmp = tmp
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                        PYTHONUNBUFFERED="1")
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.context: Any = None
        self.callers: list[Any] = []

    # ------------------------------------------------------------------ processes
    def start(self, node: str, name: str | None = None, **params: Any) -> subprocess.Popen:
        name = name or node
        cmd = [sys.executable, "-m", f"mep_ros.nodes.{node}", "--ros-args", "-r", f"__ns:={self.ns}"]
        for k, v in params.items():
            cmd += ["-p", f"{k}:={v}"]
        log = self.tmp / f"{name}.{next(_n)}.log"
        self.logs[name] = log
        fh = open(log, "wb")
        p = subprocess.Popen(cmd, env=self.env, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        fh.close()
        self.procs[name] = p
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
        from mep_ros.client import ServiceCaller

        if self.context is None:
            self.context = rclpy.Context()
            rclpy.init(context=self.context, args=[], domain_id=self.domain)
        c = ServiceCaller(context=self.context, name=f"rel_caller_{next(_n)}", namespace=self.ns)
        self.callers.append(c)
        return c

    def node(self, name: str = "rel_test") -> Any:
        """A plain node in the test's context (for publishers/subscribers)."""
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
        if self.context is not None:
            rclpy.try_shutdown(context=self.context)


@pytest.fixture
def procs(tmp_path):
    p = Procs(tmp_path)
    try:
        yield p
    finally:
        p.close()


def wait_server(c: Any, timeout: float = 30.0) -> Any:
    """Wait until the skill server answers list with a connected world; returns the SkillList."""
    from mep_msgs_py import names
    from mep_msgs_py.messages import SkillList
    from mep_ros.core.errors import CommunicationError

    def ready() -> Any:
        try:
            ok, m = c.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=2.0, discovery_timeout=1.0)
        except CommunicationError:
            return None
        return m if isinstance(m, SkillList) and m.world else None
    return wait_until(ready, timeout, 0.1, "skill_server connected to the world")
