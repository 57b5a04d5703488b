"""An action goal sent again with the same goal id when its response was lost to discovery, and its
result asked again when that answer was lost."""

from __future__ import annotations

import time
import uuid
from typing import Any, Callable

from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from unique_identifier_msgs.msg import UUID

#: a goal whose response has not come within this many seconds is sent again, same goal id (the wait
#: doubles)
GOAL_RESEND = 1.0


class Goal:
    """One action goal, sent so that a lost goal response is not a lost goal.

    A server that has not yet matched a new client's response reader drops its response (Fast DDS
    waits 100 ms, then logs ``failed to send response (timeout): client will not receive response``)
    while the goal runs: CI lost the first of 200 goals sent right after ``server_is_ready()``, and
    under 5 % packet loss such a match can lag by seconds. So the request is sent again with the
    same goal id when no response came within ``resend`` s (then 2x, 4x ...). A server that already
    has the goal rejects the copy (rclpy refuses a known id), so a rejection after a copy was sent
    is settled by asking for the goal's result: :attr:`assumed` is set and a ``STATUS_UNKNOWN``
    result means the server never had it. Drive the node's executor and call :meth:`poll` until it
    is True.
    """

    def __init__(
        self,
        client: ActionClient,
        goal: Any,
        feedback_cb: Callable[[Any], None] | None = None,
        resend: float = GOAL_RESEND,
        goal_id: UUID | None = None,
    ) -> None:
        self.client, self.goal, self.feedback_cb = client, goal, feedback_cb
        self.goal_id = goal_id if goal_id is not None else UUID(uuid=list(uuid.uuid4().bytes))
        self.handle: ClientGoalHandle | None = (
            None  #: the accepted goal's handle (its result, its cancel)
        )
        self.rejected = False
        self.assumed = (
            False  #: accepted only by inference (every answer was to a copy): see the class text
        )
        self.sent = 0
        self._wait = resend
        self._futures: list[Any] = []
        self._send()

    def _send(self) -> None:
        self._futures.append(
            self.client.send_goal_async(self.goal, self.feedback_cb, goal_uuid=self.goal_id)
        )
        self.sent += 1
        self._next = time.monotonic() + self._wait
        self._wait *= 2

    def poll(self) -> bool:
        """Whether the goal is settled (:attr:`handle` set, or :attr:`rejected`); sends a copy when
        due."""
        if self.handle is not None or self.rejected:
            return True
        answers = [f.result() for f in self._futures if f.done()]
        for gh in answers:
            if gh is not None and gh.accepted:
                self.handle = gh
                return True
        if answers and self.sent == 1:
            self.rejected = True
        # a copy was rejected: the server has the goal (its answer to the first was lost) or refused
        # it
        elif answers:
            response = self.client._action_type.Impl.SendGoalService.Response(accepted=True)
            self.handle, self.assumed = ClientGoalHandle(self.client, self.goal_id, response), True
        elif time.monotonic() >= self._next:
            self._send()
        return self.handle is not None or self.rejected


class GoalResult:
    """The result of an accepted goal, asked again when no answer came.

    A result response is lost the way a goal response is (:class:`Goal`): the server answers a
    result request before it matched the client's reader of the result service, which is a
    service of its own and matched apart from the goal service. CI under load lost 104 of 200 BUSY
    results this way: each goal was accepted and ended at once, and its result never came. So the
    request is sent again when no answer came within ``resend`` s (then 2x, 4x ...: a goal that
    runs long is asked a few times in all; the server answers each request when the goal ends).
    Drive the node's executor and call :meth:`done` until it is True.
    """

    def __init__(self, handle: ClientGoalHandle, resend: float = GOAL_RESEND) -> None:
        self.handle = handle
        self.asked = 0
        self._wait = resend
        self._futures: list[Any] = []
        self._ask()

    def _ask(self) -> None:
        self._futures.append(self.handle.get_result_async())
        self.asked += 1
        self._next = time.monotonic() + self._wait
        self._wait *= 2

    def done(self) -> bool:
        """Whether an answer came; asks again when one is due."""
        if any(f.done() for f in self._futures):
            return True
        if time.monotonic() >= self._next:
            self._ask()
        return False

    def result(self) -> Any:
        """The answer (the action's ``GetResult`` response: ``status`` and ``result``; ``None``
        before :meth:`done`)."""
        for f in self._futures:
            if f.done():
                return f.result()
        return None
