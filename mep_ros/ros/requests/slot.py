"""The one slot for a long request, without ROS: who holds it, the busy refusal naming it, the
cancel flag.

:class:`~mep_ros.ros.requests.runner.RequestRunner` runs a node's requests through a slot on its
worker thread; :class:`~mep_ros.ros.skill.service.SkillService` shares its slot with the node's
runner, so in process and behind ROS the same request is refused with the same words.
"""

from __future__ import annotations

import threading
from typing import Any, Callable


class RequestSlot:
    """Admit one request at a time (never queued): :meth:`enter` says at once why a second one
    cannot run."""

    def __init__(self) -> None:
        self.lock = threading.Lock()  # taken (non-blocking) by the one running request
        self.work_lock = threading.Lock()  # held while the work runs (shutdown waits on it)
        self.cancel_event = threading.Event()
        self.running = ""

    def enter(self, what: str) -> str:
        """Start request ``what``: '' when admitted (the caller must :meth:`leave`), else why it is
        refused."""
        if not self.lock.acquire(blocking=False):
            return f"busy: {self.running or 'another request'} is running"
        self.running = what
        self.cancel_event.clear()
        return ""

    def leave(self) -> None:
        """The admitted request ended."""
        self.running = ""
        self.lock.release()

    def hold(
        self,
        work: Callable[[], Any],
        before: Callable[[], None] | None = None,
        after: Callable[[], None] | None = None,
        after_failed: Callable[[Exception], None] | None = None,
    ) -> Any:
        """``before()``, ``work()``, then ``after()`` whatever happened, holding the work lock (the
        request entered).

        An error of ``after`` goes to ``after_failed`` (it must not hide the request's own answer).
        """
        with self.work_lock:
            try:
                if before is not None:
                    before()
                return work()
            finally:
                if after is not None:
                    try:
                        after()
                    except Exception as e:
                        if after_failed is not None:
                            after_failed(e)

    def busy(self) -> bool:
        return bool(self.running)

    def cancel(self) -> str:
        """Ask the running request to stop; what was running ('' = nothing)."""
        running = self.running
        if running:
            self.cancel_event.set()
        return running

    def stop(self, timeout: float) -> bool:
        """Cancel what runs and wait up to ``timeout`` s for its work to end (True if it did)."""
        self.cancel_event.set()
        ok = self.work_lock.acquire(timeout=timeout)
        if ok:
            self.work_lock.release()
        return ok
