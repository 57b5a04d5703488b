"""How a mep node runs: the Jazzy main pattern, work offloaded from the executor, rate-limited logs,
introspection."""

from __future__ import annotations

import faulthandler
import os
import sys
import threading
import time
import traceback
from typing import Any, Callable, Sequence

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.service_introspection import ServiceIntrospectionState

from mep_msgs_py.qos import SERVICE_EVENTS
from mep_ros.client import SERVICE_QOS
from mep_ros.core.errors import ConfigError, MepError

from . import signals
from .domain import env_domain_id

#: the longest error line a node prints (a hostile input must not make a megabyte of log)
MAX_ERROR = 2000
#: seconds the ROS teardown after ``on_shutdown`` may take before the process ends anyway (its work
# is done)
TEARDOWN_TIMEOUT = 5.0


def steady_timer(node: Node, period: float, callback: Callable[[], Any], **kw: Any) -> Any:
    """A timer of ``node`` on the steady clock: it fires every ``period`` s whatever
    ``use_sim_time`` says (a timer on the node's ROS clock stops when sim time is on and no /clock
    comes)."""
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME), **kw)


def introspect(node: Node, service: Any, enabled: bool = True) -> None:
    """Publish the service's request/response events on ``<service>/_service_event`` (for the
    recorder)."""
    if enabled:
        service.configure_introspection(
            node.get_clock(), SERVICE_EVENTS, ServiceIntrospectionState.CONTENTS
        )


def action_server(
    node: Node,
    action_type: Any,
    name: str,
    execute_callback: Callable[..., Any],
    result_timeout: float,
    cancel_callback: Callable[[Any], Any] | None = None,
    **kw: Any,
) -> ActionServer:
    """An rclpy ActionServer that accepts every goal, with goal, result and cancel services as deep
    as every mep service (:data:`~mep_ros.client.SERVICE_QOS`): rclpy's default depth of 10 answered
    11 of 50 concurrent goals. A goal that cannot run now gets a typed BUSY result, never silence.
    Every cancel is accepted (the request stops at its next step boundary); ``cancel_callback`` is
    told first."""

    def accept_cancel(goal_handle: Any) -> CancelResponse:
        if cancel_callback is not None:
            cancel_callback(goal_handle)
        return CancelResponse.ACCEPT

    return ActionServer(
        node,
        action_type,
        name,
        execute_callback=execute_callback,
        goal_callback=lambda _goal: GoalResponse.ACCEPT,
        cancel_callback=accept_cancel,
        goal_service_qos_profile=SERVICE_QOS,
        result_service_qos_profile=SERVICE_QOS,
        cancel_service_qos_profile=SERVICE_QOS,
        result_timeout=result_timeout,
        **kw,
    )


def finish_goal(goal_handle: Any, cancelled: bool, ok: bool) -> None:
    """End an action goal: canceled when its cancel was asked and honoured, else succeeded or
    aborted."""
    if cancelled and goal_handle.is_cancel_requested:
        goal_handle.canceled()
    elif ok:
        goal_handle.succeed()
    else:
        goal_handle.abort()


class RateLimitedLog:
    """Log a warning at most once per ``period`` seconds (with the count of suppressed ones):
    :meth:`warn`; :meth:`warning` logs every one."""

    def __init__(self, node: Node, period: float = 5.0) -> None:
        self.node, self.period, self.last, self.suppressed = node, period, 0.0, 0

    def warning(self, text: str) -> None:
        """A warning that is never held back."""
        self.node.get_logger().warning(text)

    def warn(self, text: str) -> None:
        now = time.monotonic()
        if now - self.last >= self.period:
            extra = f" ({self.suppressed} similar suppressed)" if self.suppressed else ""
            self.node.get_logger().warning(text + extra)
            self.last, self.suppressed = now, 0
        else:
            self.suppressed += 1


#: allocations from this size on get their own mapping, returned to the OS when freed (glibc's
# M_MMAP_THRESHOLD)
MMAP_THRESHOLD = 256 * 1024


def return_big_buffers() -> bool:
    """Make glibc give every big buffer (a received 1 MiB message, its copies) back to the OS when
    it is freed.

    By default glibc raises its mmap threshold to the size of the last freed mapped block (up to 32
    MiB), so after the first 1 MiB message is freed every later one comes from the heap, which keeps
    the memory: a flood of 1 MiB transitions left each node ~0.9 GB larger for good. A fixed
    threshold (``mallopt``) turns that off. False where there is no glibc (nothing changes)."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(-3, MMAP_THRESHOLD))  # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        return False


def _quiet_when_stopping(unraisable: Any) -> None:
    """Drop the errors of half-built rclpy objects' ``__del__`` once a stop was requested (else the
    default)."""
    if rclpy.ok() and not signals.requested:
        sys.__unraisablehook__(unraisable)


def run(
    name: str,
    make_node: Callable[[], Node],
    args: Sequence[str] | None = None,
    make_executor: Callable[[], Any] | None = None,
) -> int:
    """The Jazzy main pattern: init, spin, clean shutdown on Ctrl-C / SIGTERM / external shutdown.

    A ``ROS_DOMAIN_ID`` that is not an integer 0..232 ends it at once with a one-line error, exit 2.
    It is a process's main: once ``node.on_shutdown`` is done, the process ends within
    :data:`TEARDOWN_TIMEOUT` s even if the teardown hangs (:func:`exit_after_teardown`).
    """
    signals.while_starting()
    sys.unraisablehook = _quiet_when_stopping
    try:
        env_domain_id()
    except ConfigError as e:
        print(f"{name}: error: {e}", file=sys.stderr)
        return 2
    return_big_buffers()
    rclpy.init(args=args if args is None else list(args))
    node = None
    executor = None
    code = 0
    try:
        node = make_node()
        executor = make_executor() if make_executor else SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not signals.requested:
            executor.spin_once(timeout_sec=0.5)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as e:  # a bug: show it, exit non-zero, never a silent hang
        if not rclpy.ok() or signals.requested:
            # SIGINT/SIGTERM shut the context down while a callback ran (a timer asking the graph, a
            # publish): rcl then raises "context is invalid". That is the requested stop, not a
            # crash.
            pass
        elif isinstance(e, MepError):
            print(f"{name}: error: {str(e)[:MAX_ERROR]}", file=sys.stderr)
            code = 1
        else:
            traceback.print_exc()
            code = 1
    finally:
        if node is not None and hasattr(node, "on_shutdown"):
            try:
                node.on_shutdown()
            except Exception as e:
                print(f"{node.get_name()}: shutdown error: {e}", file=sys.stderr)
        exit_after_teardown(name, code)
        if executor is not None:
            try:
                executor.shutdown(timeout_sec=1.0)
            except Exception:
                pass
        if node is not None:
            try:
                node.destroy_node()
            except Exception:
                pass
        rclpy.try_shutdown()
    return code


def exit_after_teardown(name: str, code: int, timeout: float = TEARDOWN_TIMEOUT) -> threading.Timer:
    """End the process with ``code`` if what follows (executor, node and context teardown,
    interpreter exit) has not ended it within ``timeout`` s; the stacks of its threads go to stderr
    first.

    The node's own work (a bag finished, a library saved) is done by then. Once in a fresh-clone CI
    a recorder whose bag was finished was still alive 30 s after SIGINT (a multihost run after a
    link cut): a teardown stuck inside DDS must not turn a clean stop into a kill.
    """

    def stuck() -> None:
        print(
            f"{name}: the ROS teardown did not finish within {timeout:g} s after the node's work "
            f"was done; exiting with {code}. Where each thread was:",
            file=sys.stderr,
            flush=True,
        )
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stderr.flush()
        os._exit(code)

    timer = threading.Timer(timeout, stuck)
    timer.daemon = True  # never holds the process up itself
    timer.start()
    return timer


class Offload:
    """Run blocking work on one worker thread and ``await`` it from an ``async`` ROS callback.

    The node spins a SingleThreadedExecutor; a long service callback is ``async def`` in a
    Reentrant group and awaits :meth:`run`, so the executor keeps serving other callbacks
    (busy refusals, cancel, list, subscriptions) meanwhile. The worker completes an rclpy
    Future with a done-callback registered, which triggers the executor's guard condition and
    wakes it: no polling, no MultiThreadedExecutor (measured 10x slower here, see docs/ros.md).
    """

    def __init__(self, node: Node, name: str) -> None:
        from concurrent.futures import ThreadPoolExecutor

        self.node = node
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix=name)

    async def run(self, fn: Callable[[], Any]) -> Any:
        from rclpy.task import Future

        fut = Future(executor=self.node.executor)
        fut.add_done_callback(lambda _f: None)  # makes set_result wake the executor

        def done(pf: Any) -> None:
            try:
                exc = pf.exception()
                if exc is not None:
                    fut.set_exception(exc)
                else:
                    fut.set_result(pf.result())
            except Exception:  # the executor is gone: a stop, nobody waits for this any more
                if rclpy.ok() and not signals.requested:
                    raise

        self.pool.submit(fn).add_done_callback(done)
        return await fut

    def shutdown(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)
