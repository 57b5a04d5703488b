"""In-process nodes of one test (``RosHarness``): a private rclpy Context on its own domain, each
node spun on a background thread; the ``ros`` fixture (test/conftest.py) gives each test one."""

from __future__ import annotations

import itertools
import threading
import uuid

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from ..conftest import domain_id

_count = itertools.count()


class RosHarness:
    """Nodes of one test, each on its own SingleThreadedExecutor thread, in one private Context on
    its own domain."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[], domain_id=domain_id())
        self.ns = f"/t{uuid.uuid4().hex[:8]}"
        self.spinners: list[tuple[object, SingleThreadedExecutor, threading.Thread]] = []
        self.callers: list[object] = []

    def start(self, cls, namespace=None, **params):
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        node = cls(
            context=self.context, namespace=namespace or self.ns, parameter_overrides=overrides
        )
        ex = SingleThreadedExecutor(context=self.context)
        ex.add_node(node)
        stop = threading.Event()

        def spin() -> None:
            while not stop.is_set() and self.context.ok():
                try:
                    ex.spin_once(timeout_sec=0.05)
                except Exception:
                    if stop.is_set() or not self.context.ok():
                        return
                    raise

        th = threading.Thread(target=spin, daemon=True)
        th.stop = stop  # type: ignore[attr-defined]
        th.start()
        self.spinners.append((node, ex, th))
        return node

    def caller(self, namespace=None):
        from mep_ros.client import ServiceCaller

        c = ServiceCaller(
            context=self.context, name=f"test_caller_{next(_count)}", namespace=namespace or self.ns
        )
        self.callers.append(c)
        return c

    def close(self) -> None:
        for c in self.callers:
            c.close()
        for node, ex, th in reversed(self.spinners):
            th.stop.set()  # type: ignore[attr-defined]
            th.join(timeout=5)
            if hasattr(node, "on_shutdown"):
                node.on_shutdown()
            ex.shutdown(timeout_sec=1)
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
