"""A thread-shared, timeout-bounded service caller on a private node and executor, with resend.

The calling pattern decides ROS speed (docs/ros.md, scripts/bench_ros.py):
``rclpy.spin_until_future_complete`` in a loop leaks executor tasks and grows to ~90 ms per call; a
*persistent* executor driven by ``spin_once`` until the future is done stays at ~0.3 ms.
:class:`ServiceCaller` is that pattern: a private helper node in the caller's context with its own
``SingleThreadedExecutor``, so it works whether or not (and however) the user's node is being spun,
including from inside a service callback of another executor. Every wait has a timeout.
"""

from __future__ import annotations

import itertools
import threading
import time
from typing import Any, Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from mep_ros.core.errors import CommunicationError

from .qos import SERVICE_QOS

_ids = itertools.count()


class ServiceCaller:
    """Call typed services synchronously with timeouts, on a private node and executor.

    Thread-safe, and calls from several threads run side by side: a call holds no lock while it
    waits, only while it spins the private executor (at most 0.1 s at a time), and whichever thread
    spins delivers every thread's answers (a long ``train`` on one thread does not hold up a
    ``list`` on another). ``close()`` destroys the helper node.
    """

    def __init__(
        self,
        context: Any = None,
        name: str = "mep_caller",
        namespace: str | None = None,
        parent: Node | None = None,
    ) -> None:
        if parent is not None:
            context = parent.context
            namespace = parent.get_namespace() if namespace is None else namespace
        self.context = context
        self.node = rclpy.create_node(
            f"{name}_{next(_ids)}",
            context=context,
            namespace=namespace or "",
            use_global_arguments=False,
            start_parameter_services=False,
            enable_rosout=False,
        )
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._clients: dict[str, Any] = {}
        self._clients_lock = threading.Lock()
        # one thread at a time spins the executor (and touches an ActionClient, which rclpy does not
        # lock)
        self._lock = threading.RLock()
        self.calls = 0

    def client(self, srv_type: Any, service: str) -> Any:
        """The (cached) client of ``service`` (of type ``srv_type``)."""
        with self._clients_lock:
            cli = self._clients.get(service)
            if cli is None:
                cli = self.node.create_client(srv_type, service, qos_profile=SERVICE_QOS)
                self._clients[service] = cli
        if cli.srv_type is not srv_type:
            raise CommunicationError(
                f"service {self._full(service)}: already used as {cli.srv_type.__name__}"
            )
        return cli

    def spin_once(self, timeout: float) -> None:
        """Process callbacks for up to ``timeout`` s; if another thread is spinning, wait (that long
        at most) instead."""
        got = (
            self._lock.acquire(timeout=timeout)
            if timeout > 0
            else self._lock.acquire(blocking=False)
        )
        if got:
            try:
                self.executor.spin_once(timeout_sec=timeout)
            except Exception:
                if self.context_ok():
                    raise
                # rclpy raises RCLError / ExternalShutdownException when the context ends mid-spin
                # (Ctrl-C)
                raise CommunicationError(
                    f"{self.node.get_fully_qualified_name()}: the ROS context was shut down during "
                    "a call"
                ) from None
            finally:
                self._lock.release()

    def spin(self, seconds: float) -> None:
        """Process this node's callbacks (subscriptions added to :attr:`node`) for ``seconds``."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self.spin_once(min(left, 0.05))

    def wait_for(self, srv_type: Any, service: str, timeout: float) -> bool:
        """Wait (spinning) until ``service`` has a server; False on timeout."""
        cli = self.client(srv_type, service)
        end = time.monotonic() + timeout
        while not cli.service_is_ready():
            if time.monotonic() >= end or not self.context_ok():
                return False
            self.spin_once(0.02)
        return True

    def context_ok(self) -> bool:
        return self.context.ok() if self.context is not None else rclpy.ok()

    def prepare(self, *services: tuple[Any, str]) -> None:
        """Create the clients of ``(srv_type, service)`` pairs now, so discovery is long done at
        their first call.

        A server drops its response to a client whose response reader it has not matched yet (see
        :class:`Goal`); a client made at its first call (a save at the end of a training) meets
        that.
        """
        for srv_type, service in services:
            self.client(srv_type, service)

    def call(
        self,
        srv_type: Any,
        service: str,
        request: Any = None,
        timeout: float = 10.0,
        discovery_timeout: float | None = None,
        cancel: Callable[[], bool] | None = None,
        resend: float | None = None,
    ) -> Any:
        """Call ``service`` with ``request`` (default: an empty one) and return its response.

        :class:`CommunicationError` when the server does not appear or answer in time.

        ``discovery_timeout`` (default: ``timeout``) bounds the wait for the server to appear;
        ``cancel`` (polled) abandons the wait early. ``resend`` (for requests that are safe to
        repeat: a list, a save, an observation) sends the request again when no answer came within
        ``resend`` s (then 2x, 4x ...): the first answer wins, so a response lost to discovery costs
        seconds, not the whole timeout.
        """
        cli = self.client(srv_type, service)
        start = time.monotonic()
        dt = timeout if discovery_timeout is None else discovery_timeout
        if not cli.service_is_ready() and not self.wait_for(srv_type, service, dt):
            raise CommunicationError(
                f"service {self._full(service)} is not available (waited {dt:.1f} s)"
            )
        req = request if request is not None else srv_type.Request()
        futs = [cli.call_async(req)]
        wait = resend
        again = time.monotonic() + resend if resend else float("inf")
        end = start + timeout
        while not any(f.done() for f in futs):
            now = time.monotonic()
            left = end - now
            if left <= 0 or (cancel is not None and cancel()) or not self.context_ok():
                for f in futs:
                    cli.remove_pending_request(f)
                if left <= 0:
                    raise CommunicationError(
                        f"service {self._full(service)} did not answer within {timeout:.1f} s"
                    )
                raise CommunicationError(f"call to {self._full(service)} abandoned")
            if now >= again:
                futs.append(cli.call_async(req))
                wait *= 2
                again = now + wait
            self.spin_once(min(left, again - now, 0.1))
        with self._clients_lock:
            self.calls += 1
        fut = next(f for f in futs if f.done())
        for f in futs:
            if f is not fut:
                cli.remove_pending_request(f)
        res = fut.result()
        if res is None:  # pragma: no cover - rclpy sets an exception instead
            raise CommunicationError(f"service {self._full(service)} returned nothing")
        return res

    def call_async(self, srv_type: Any, service: str, request: Any = None) -> Any:
        """Start a call without waiting (for tick-based callers such as behaviour trees).

        Drive it with :meth:`poll`; ``remove`` it with :meth:`abandon`. The server must be known
        (see :meth:`wait_for`), else :class:`CommunicationError`.
        """
        cli = self.client(srv_type, service)
        if not cli.service_is_ready():
            raise CommunicationError(f"service {self._full(service)} is not available")
        return cli.call_async(request if request is not None else srv_type.Request())

    def poll(self, future: Any, timeout: float = 0.0) -> bool:
        """Spin once (up to ``timeout`` s); whether ``future`` is done."""
        if not future.done():
            self.spin_once(timeout)
        return future.done()

    def abandon(self, service: str, future: Any) -> None:
        """Forget a pending call (the server keeps running; cancel it separately)."""
        cli = self._clients.get(service)
        if cli is not None:
            cli.remove_pending_request(future)

    def _full(self, service: str) -> str:
        ns = self.node.get_namespace().rstrip("/")
        return service if service.startswith("/") else f"{ns}/{service}"

    def close(self) -> None:
        """Destroy the helper node and its executor."""
        with self._lock:
            try:
                self.executor.remove_node(self.node)
                self.executor.shutdown(timeout_sec=0.5)
            except Exception:  # shutting down a dead context
                pass
            try:
                self.node.destroy_node()
            except Exception:
                pass
