"""One long request at a time on a ROS node: the request runner of the skill server and the goal
executor.

A second long request while one runs is refused at once with ``Reply.BUSY`` (never queued, never
blocking the executor); the work runs on the node's worker thread
(:class:`~mep_ros.ros.process.runtime.Offload`) so list, cancel and subscriptions keep being served;
a cancel sets :attr:`cancel_event`, which the work polls at step boundaries; every error becomes a
typed refusal with its code.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable

from rclpy.executors import ExternalShutdownException

from mep_msgs.msg import Reply
from mep_msgs_py.errors import MessageError
from mep_ros.core.errors import (
    BusyError,
    CancelledError,
    CommunicationError,
    ConfigError,
    LibraryError,
    MepError,
    PathError,
    UnknownNameError,
)
from mep_ros.ros.process.runtime import Offload

from .slot import RequestSlot

#: exception class -> reply code (the first match in this order wins)
CODES: tuple[tuple[type[BaseException], int], ...] = (
    (CommunicationError, Reply.WORLD_ERROR),
    (UnknownNameError, Reply.UNKNOWN_SKILL),
    (LibraryError, Reply.LIBRARY_ERROR),
    (PathError, Reply.FILE_ERROR),
    (CancelledError, Reply.CANCELLED),
    (BusyError, Reply.BUSY),
    (MessageError, Reply.BAD_REQUEST),
    (ConfigError, Reply.BAD_REQUEST),
    (MepError, Reply.BAD_REQUEST),
)


def code_of(e: BaseException) -> int:
    """The reply code of an exception (``INTERNAL`` for a bug)."""
    for cls, code in CODES:
        if isinstance(e, cls):
            return code
    return Reply.INTERNAL


class RequestRunner:
    """Run long requests one at a time on a worker thread; refuse the others at once.

    Admission is a :class:`~mep_ros.ros.requests.slot.RequestSlot` (``slot``: a service's own,
    shared).
    """

    def __init__(self, node: Any, name: str, slot: RequestSlot | None = None) -> None:
        self.node = node
        self.offload = Offload(node, f"{name}_worker")
        self.slot = slot if slot is not None else RequestSlot()

    @property
    def lock(self) -> threading.Lock:
        return self.slot.lock

    @property
    def cancel_event(self) -> threading.Event:
        return self.slot.cancel_event

    @property
    def running(self) -> str:
        return self.slot.running

    def busy(self) -> bool:
        return self.slot.busy()

    async def run(
        self,
        what: str,
        work: Callable[[], Any],
        refuse: Callable[[int, str], Any],
        before: Callable[[], None] | None = None,
        after: Callable[[], None] | None = None,
    ) -> Any:
        """``work()`` on the worker thread, or ``refuse(code, message)`` (busy, or an error in
        ``work``)."""
        busy = self.slot.enter(what)
        if busy:
            return refuse(Reply.BUSY, busy)
        try:
            return await self.offload.run(lambda: self._locked(what, work, refuse, before, after))
        finally:
            self.slot.leave()

    def _locked(
        self,
        what: str,
        work: Callable[[], Any],
        refuse: Callable[[int, str], Any],
        before: Callable[[], None] | None,
        after: Callable[[], None] | None,
    ) -> Any:
        def after_failed(e: Exception) -> None:
            self.node.get_logger().warning(f"after {what}: {e}")

        try:
            return self.slot.hold(work, before, after, after_failed)
        except ExternalShutdownException:  # the node is stopping (SIGINT/SIGTERM): not a bug
            return refuse(Reply.CANCELLED, f"{what}: stopped, the node is shutting down")
        except Exception as e:  # every failure becomes a typed answer; the node keeps serving
            code = code_of(e)
            if code == Reply.INTERNAL:
                self.node.get_logger().error(f"{what}: internal error {type(e).__name__}: {e}")
                return refuse(code, f"{what}: internal error {type(e).__name__}: {e}")
            return refuse(code, f"{what}: {e}")

    def cancel(self) -> str:
        """Ask the running request to stop; what was running ('' = nothing)."""
        return self.slot.cancel()

    def shutdown(self, timeout: float = 10.0) -> bool:
        """Cancel the running request and wait for the worker to let go (True if it did)."""
        ok = self.slot.stop(timeout)
        self.offload.shutdown()
        return ok


class BusyWait:
    """The time a caller has waited, in all, for a peer that answers BUSY; spent after ``timeout``
    seconds.

    The first BUSY starts the clock; :meth:`pause` grows from 50 ms to 0.5 s (a long training is not
    polled 20 times a second); :meth:`reason` says how long and what the peer was busy with.
    """

    def __init__(self, timeout: float) -> None:
        self.timeout = float(timeout)
        self.first: float | None = None
        self.tries = 0
        self.last = ""

    def spent(self, message: str) -> bool:
        """Record one BUSY answer (``message``: the peer's reason); True when the wait is over."""
        now = time.monotonic()
        if self.first is None:
            self.first = now
        self.tries += 1
        self.last = message
        return now - self.first >= self.timeout

    def waited(self) -> float:
        return 0.0 if self.first is None else time.monotonic() - self.first

    def pause(self) -> float:
        """How long to wait before the next try (never past the end of the wait)."""
        left = self.timeout - self.waited()
        return max(0.0, min(0.05 * 2 ** min(self.tries - 1, 4), 0.5, left))

    def reason(self) -> str:
        return (
            f"the skill server stayed busy for {self.waited():.1f} s ({self.tries} tries; "
            f"parameter busy_timeout = {self.timeout:g} s): {self.last}"
        )
