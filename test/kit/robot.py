"""The demo robot and the robot bridge as real processes of one test (``Cell``), and a client node
to call them.

The test talks to them with plain rclpy clients in a private Context of the same per-test DDS domain
and namespace. Every process started here is stopped (SIGINT, then SIGKILL) by its PID at the end.
The ``cell`` and ``running`` fixtures (test/conftest.py) give a test one.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from ..conftest import domain_id, wait_until
from .paths import CONFIG, EXAMPLES, REPO
from .procs import Proc, ros_env, stop

ROBOT = EXAMPLES / "tabletop_robot.py"
TABLETOP = CONFIG / "robots" / "tabletop.yaml"


class Cell:
    """The demo robot and the bridge (processes) and a client node of one test."""

    def __init__(self, tmp: Path) -> None:
        self.domain = domain_id()
        self.ns = f"/rb{uuid.uuid4().hex[:8]}"
        self.tmp = tmp
        self.env = ros_env(self.domain)
        self.procs: dict[str, subprocess.Popen] = {}
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=self.domain)
        self.node = Node(f"test_{uuid.uuid4().hex[:6]}", namespace=self.ns, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clients: dict[str, Any] = {}

    # ------------------------------------------------------------------ processes
    def start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        p = Proc(
            cmd + ["--ros-args", "-r", f"__ns:={self.ns}"],
            self.env,
            self.tmp / f"{name}.log",
            cwd=REPO,
        ).p
        self.procs[name] = p
        return p

    def start_robot(self, **params: Any) -> subprocess.Popen:
        args = [a for k, v in params.items() for a in ("-p", f"{k}:={v}")]
        return self.start(
            "robot", [sys.executable, str(ROBOT)] + (["--ros-args"] + args if args else [])
        )

    def start_bridge(self, config: Path = TABLETOP) -> subprocess.Popen:
        return self.start(
            "bridge",
            [
                sys.executable,
                "-m",
                "mep_ros.nodes.robot_bridge",
                "--ros-args",
                "-p",
                f"config:={config}",
            ],
        )

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()

    def assert_alive(self, name: str) -> None:
        p = self.procs.get(name)
        if p is not None and p.poll() is not None:
            raise AssertionError(f"{name} exited with {p.returncode}:\n{self.log(name)[-3000:]}")

    def stop(self, name: str) -> None:
        stop(self.procs.pop(name), 5)

    def close(self) -> None:
        for name in list(self.procs):
            self.stop(name)
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # ------------------------------------------------------------------ calls
    def call(self, srv_type: Any, name: str, timeout: float = 10.0, **fields: Any) -> Any:
        cli = self.clients.get(name)
        if cli is None:
            cli = self.clients[name] = self.node.create_client(srv_type, name)
        end = time.monotonic() + timeout
        while not cli.service_is_ready():
            if time.monotonic() > end:
                raise AssertionError(
                    f"service {self.ns}/{name} did not come up within {timeout:g} s"
                )
            self.executor.spin_once(timeout_sec=0.05)
        fut = cli.call_async(srv_type.Request(**fields))
        while not fut.done():
            if time.monotonic() > end:
                cli.remove_pending_request(fut)
                raise AssertionError(f"{self.ns}/{name} did not answer within {timeout:g} s")
            self.executor.spin_once(timeout_sec=0.05)
        return fut.result()

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def act(self, action: str, timeout: float = 10.0) -> Any:
        from mep_msgs.srv import Act

        return self.call(Act, "world/act", timeout, action=action)

    def reset(self) -> Any:
        from mep_msgs.srv import Reset

        return self.call(Reset, "world/reset")

    def observe(self) -> Any:
        from mep_msgs.srv import Observe

        return self.call(Observe, "world/observe")

    def sim(self, panel: str, on: bool) -> None:
        """The demo robot's test panel, called from a participant of its own made for this call (a
        fresh client sees the service at once, whatever the test node's discovery data hold); a
        robot that exited is said with its log's tail rather than as a service that did not come
        up."""
        from rclpy.executors import SingleThreadedExecutor
        from std_srvs.srv import SetBool

        ctx = rclpy.Context()
        rclpy.init(args=[], context=ctx, domain_id=self.domain)
        try:
            node = Node(f"panel_{uuid.uuid4().hex[:6]}", namespace=self.ns, context=ctx)
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            cli = node.create_client(SetBool, f"sim/{panel}")
            end = time.monotonic() + 30
            while not cli.service_is_ready():
                self.assert_alive("robot")
                assert time.monotonic() < end, (
                    f"service {self.ns}/sim/{panel} did not come up within 30 s"
                )
                ex.spin_once(timeout_sec=0.05)
            fut = cli.call_async(SetBool.Request(data=on))
            while not fut.done():
                assert time.monotonic() < end, f"{self.ns}/sim/{panel} did not answer within 30 s"
                ex.spin_once(timeout_sec=0.05)
            assert fut.result().success
            ex.shutdown(timeout_sec=1)
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)

    def counts(self) -> dict[str, int]:
        from std_srvs.srv import Trigger

        return json.loads(self.call(Trigger, "sim/counts").message)

    until = staticmethod(wait_until)
    tabletop = TABLETOP

    def ready(self, timeout: float = 20.0) -> None:
        """Wait until the bridge reads every feature (observe says OK)."""
        from mep_msgs.srv import Observe

        def ok() -> bool:
            try:
                return self.call(Observe, "world/observe", timeout=3.0).reply.code == 0
            except (
                AssertionError
            ):  # a reply lost just after discovery (CI, once): observe is idempotent, ask again
                return False

        wait_until(ok, timeout, "the bridge to read every feature")
