"""Blocking, timeout-bounded clients for the mep services, usable from any rclpy node or script.

The calling pattern decides ROS speed (PERF_NOTES §4): ``rclpy.spin_until_future_complete`` in a
loop leaks executor tasks and grows to ~90 ms per call; a *persistent* executor driven by
``spin_once`` until the future is done stays at ~0.3 ms. :class:`ServiceCaller` is that pattern:
a private helper node in the caller's context with its own ``SingleThreadedExecutor``, so it
works whether or not (and however) the user's node is being spun, including from inside a
service callback of another executor. Every wait has a timeout.

Example::

    rclpy.init()
    node = rclpy.create_node("my_task", namespace="/mep")
    skills = SkillClient(node)
    print(skills.list_skills())
    result = skills.execute("necklace_to_1", timeout=30.0)
    print(result.success, result.steps, result.arm)
"""

from __future__ import annotations

import itertools
import threading
import time
from typing import Any, Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from mep_msgs_py import names
from mep_msgs_py.messages import (Message, Proposal, Reply, SkillList, SkillResult, TrainReport, decode)
from mep_ros.core.errors import CommunicationError, MessageError

_ids = itertools.count()

#: QoS of every mep service and service client (both ends use it). The ROS default (reliable,
#: KEEP_LAST 10) silently drops requests beyond ~10 in flight: a burst of 1,000 ``call_async``
#: calls got 22 answers and 978 never came back. A depth of 1,000 on the client's request writer
#: and the server's request reader keeps a burst of 1,000 (tested in test/reliability/test_load.py);
#: beyond that the oldest requests are dropped and their callers time out.
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)


class ServiceCaller:
    """Call ``std_srvs/Trigger`` services synchronously with timeouts, on a private node and executor.

    Thread-safe (one call at a time). ``close()`` destroys the helper node.
    """

    def __init__(self, context: Any = None, name: str = "mep_caller", namespace: str | None = None,
                 parent: Node | None = None) -> None:
        if parent is not None:
            context = parent.context
            namespace = parent.get_namespace() if namespace is None else namespace
        self.context = context
        self.node = rclpy.create_node(f"{name}_{next(_ids)}", context=context, namespace=namespace or "",
                                      use_global_arguments=False, start_parameter_services=False,
                                      enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._clients: dict[str, Any] = {}
        self._lock = threading.RLock()
        self.calls = 0

    def client(self, service: str) -> Any:
        """The (cached) client of ``service``."""
        cli = self._clients.get(service)
        if cli is None:
            cli = self.node.create_client(Trigger, service, qos_profile=SERVICE_QOS)
            self._clients[service] = cli
        return cli

    def spin(self, seconds: float) -> None:
        """Process this node's callbacks (subscriptions added to :attr:`node`) for ``seconds``."""
        with self._lock:
            end = time.monotonic() + seconds
            while True:
                left = end - time.monotonic()
                if left <= 0:
                    break
                self.executor.spin_once(timeout_sec=min(left, 0.05))

    def wait_for(self, service: str, timeout: float) -> bool:
        """Wait (spinning) until ``service`` has a server; False on timeout."""
        with self._lock:
            cli = self.client(service)
            end = time.monotonic() + timeout
            while not cli.service_is_ready():
                if time.monotonic() >= end or not self.context_ok():
                    return False
                self.executor.spin_once(timeout_sec=0.02)
            return True

    def context_ok(self) -> bool:
        return self.context.ok() if self.context is not None else rclpy.ok()

    def call(self, service: str, timeout: float = 10.0, discovery_timeout: float | None = None,
             cancel: Callable[[], bool] | None = None) -> Trigger.Response:
        """Call ``service`` and return its response; :class:`CommunicationError` on timeout.

        ``discovery_timeout`` (default: ``timeout``) bounds the wait for the server to appear;
        ``cancel`` (polled) abandons the wait early.
        """
        with self._lock:
            cli = self.client(service)
            start = time.monotonic()
            dt = timeout if discovery_timeout is None else discovery_timeout
            if not cli.service_is_ready() and not self.wait_for(service, dt):
                raise CommunicationError(f"service {self._full(service)} is not available (waited {dt:.1f} s)")
            fut = cli.call_async(Trigger.Request())
            end = start + timeout
            while not fut.done():
                left = end - time.monotonic()
                if left <= 0 or (cancel is not None and cancel()) or not self.context_ok():
                    cli.remove_pending_request(fut)
                    if left <= 0:
                        raise CommunicationError(f"service {self._full(service)} did not answer within {timeout:.1f} s")
                    raise CommunicationError(f"call to {self._full(service)} abandoned")
                self.executor.spin_once(timeout_sec=min(left, 0.1))
            self.calls += 1
            res = fut.result()
            if res is None:  # pragma: no cover - rclpy sets an exception instead
                raise CommunicationError(f"service {self._full(service)} returned nothing")
            return res

    def call_async(self, service: str) -> Any:
        """Start a call without waiting (for tick-based callers such as behaviour trees).

        Drive it with :meth:`poll`; ``remove`` it with :meth:`abandon`. The server must be known
        (see :meth:`wait_for`), else :class:`CommunicationError`.
        """
        with self._lock:
            cli = self.client(service)
            if not cli.service_is_ready():
                raise CommunicationError(f"service {self._full(service)} is not available")
            return cli.call_async(Trigger.Request())

    def poll(self, future: Any, timeout: float = 0.0) -> bool:
        """Spin once (up to ``timeout`` s); whether ``future`` is done."""
        with self._lock:
            if not future.done():
                self.executor.spin_once(timeout_sec=timeout)
            return future.done()

    def abandon(self, service: str, future: Any) -> None:
        """Forget a pending call (the server keeps running; cancel it separately)."""
        with self._lock:
            self.client(service).remove_pending_request(future)

    def call_json(self, service: str, expected: type[Message] | None = None, timeout: float = 10.0,
                  **kw: Any) -> tuple[bool, Message]:
        """Call and decode the response's JSON message: ``(success, message)``."""
        res = self.call(service, timeout=timeout, **kw)
        try:
            msg = decode(res.message)
        except MessageError:
            msg = Reply(ok=bool(res.success), message=res.message)
        if expected is not None and not isinstance(msg, expected) and not isinstance(msg, Reply):
            raise MessageError(f"{self._full(service)}: expected {expected.TYPE}, got {msg.TYPE}")
        return bool(res.success), msg

    def _full(self, service: str) -> str:
        ns = self.node.get_namespace().rstrip("/")
        return service if service.startswith("/") else f"{ns}/{service}"

    def close(self) -> None:
        """Destroy the helper node and its executor."""
        with self._lock:
            try:
                self.executor.remove_node(self.node)
                self.executor.shutdown(timeout_sec=0.5)
            except Exception:  # noqa: BLE001 - shutting down a dead context
                pass
            try:
                self.node.destroy_node()
            except Exception:  # noqa: BLE001
                pass


class SkillClient:
    """A blocking facade over the skill server's services for use in any rclpy node or script.

    ``SkillClient(node)`` creates a private helper node in ``node``'s context and namespace, so
    it neither needs nor disturbs the executor that spins ``node``.
    """

    def __init__(self, node: Node, namespace: str | None = None, server_timeout: float = 10.0) -> None:
        self.caller = ServiceCaller(parent=node, name=f"{node.get_name()}_skill_client", namespace=namespace)
        self.server_timeout = server_timeout

    def wait_ready(self, timeout: float = 10.0) -> bool:
        """Whether the skill server answers ``skill_server/list`` within ``timeout``."""
        return self.caller.wait_for(names.SKILL_SERVER_LIST, timeout)

    def list_skills(self, timeout: float = 10.0) -> list[str]:
        """The skills the server currently offers."""
        ok, msg = self.caller.call_json(names.SKILL_SERVER_LIST, SkillList, timeout=timeout)
        if not isinstance(msg, SkillList):
            raise CommunicationError(f"skill_server/list failed: {getattr(msg, 'message', msg)}")
        return list(msg.skills)

    def execute(self, skill: str, timeout: float = 60.0) -> SkillResult:
        """Run ``skill`` from the current state; the result says whether it reached its effect."""
        ok, msg = self.caller.call_json(names.skill_execute(skill), SkillResult, timeout=timeout,
                                        discovery_timeout=min(timeout, self.server_timeout))
        if isinstance(msg, SkillResult):
            return msg
        return SkillResult(skill=skill, success=False, message=getattr(msg, "message", str(msg)))

    def propose(self, skill: str, timeout: float = 10.0) -> Proposal:
        """The arm the server would pick now for ``skill``, with its scores, without acting."""
        ok, msg = self.caller.call_json(names.skill_propose(skill), Proposal, timeout=timeout)
        if not isinstance(msg, Proposal):
            raise CommunicationError(f"propose {skill} failed: {getattr(msg, 'message', msg)}")
        return msg

    def train(self, timeout: float = 600.0) -> TrainReport:
        """Run the server's training (``train_steps`` primitive steps)."""
        ok, msg = self.caller.call_json(names.SKILL_SERVER_TRAIN, TrainReport, timeout=timeout)
        if not isinstance(msg, TrainReport):
            raise CommunicationError(f"skill_server/train failed: {getattr(msg, 'message', msg)}")
        return msg

    def cancel(self, timeout: float = 5.0) -> bool:
        """Ask the server to stop its running execution or training."""
        ok, _ = self.caller.call_json(names.SKILL_SERVER_CANCEL, timeout=timeout)
        return ok

    def save(self, timeout: float = 30.0) -> Reply:
        """Ask the server to save its library now."""
        _, msg = self.caller.call_json(names.SKILL_SERVER_SAVE, Reply, timeout=timeout)
        return msg  # type: ignore[return-value]

    def close(self) -> None:
        self.caller.close()
