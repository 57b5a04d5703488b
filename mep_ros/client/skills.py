"""The user-facing facade over the skill server: its ``ExecuteSkill`` action and its services.

Every reply carries a ``mep_msgs/Reply`` (``code`` constant and ``message``); a refusal is a
typed result with ``success == False``, never an exception, except when the server does not
answer at all (:class:`~mep_ros.core.errors.CommunicationError`).
"""

from __future__ import annotations

import time
from typing import Any, Callable

from action_msgs.msg import GoalStatus
from rclpy.node import Node

from mep_msgs.action import ExecuteSkill
from mep_msgs.msg import Reply, SkillResult
from mep_msgs.srv import Cancel, Execute, ListSkills, LoadLibrary, Propose, SaveLibrary, Train
from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError

from .caller import ServiceCaller
from .goal import Goal, GoalResult
from .qos import action_client


def train_request(steps: int = 0, until_learned: bool | None = None) -> Any:
    """A ``Train`` request: ``steps`` (0 = the server's ``train_steps``) and its stop rule
    (``until_learned`` True: stop once learned, ``steps`` the cap; False: all the steps; None: the
    server's parameter decides)."""
    stop = (
        Train.Request.DEFAULT
        if until_learned is None
        else Train.Request.UNTIL_LEARNED
        if until_learned
        else Train.Request.FIXED
    )
    return Train.Request(steps=int(steps), stop=stop)


#: after an action's result, how long a client waits at most for the last step's feedback (sent
# before it)
FEEDBACK_GRACE = 2.0


class SkillCall:
    """A skill running through the ``ExecuteSkill`` action: poll it, read its feedback, cancel it.

    Made by :meth:`SkillClient.execute_async`; :meth:`poll` drives the client's private executor
    (so it works from a behaviour tree's tick), :attr:`feedback` is the latest feedback.
    """

    def __init__(
        self,
        client: "SkillClient",
        skill: str,
        goal: Goal | None,
        feedback_cb: Callable[[Any], None] | None,
    ) -> None:
        self.client, self.skill = client, skill
        self._goal: Goal | None = goal
        self._goal_handle: Any = None
        self._result_future: Any = None
        self._result: SkillResult | None = None
        self._arrived: SkillResult | None = (
            None  # the result, held until the last step's feedback is in
        )
        self._drain_until = 0.0
        self._cancel = ""  # "" | "wanted" (sent once the goal is accepted) | "sent"
        self._user_cb = feedback_cb
        self.feedback: Any = None
        self.feedbacks = 0

    def _on_feedback(self, msg: Any) -> None:
        self.feedback = msg.feedback
        self.feedbacks += 1
        if self._user_cb is not None:
            self._user_cb(msg.feedback)

    def _advance(self) -> None:
        if self._result is not None:
            return
        if self._goal_handle is None and self._goal is not None and self._goal.poll():
            if self._goal.rejected:
                self._result = SkillResult(
                    reply=Reply(code=Reply.BUSY, message="goal rejected by the skill server"),
                    skill=self.skill,
                    success=False,
                )
                return
            self._goal_handle = self._goal.handle
            self._result_future = GoalResult(self._goal_handle)
            self._send_cancel()
        if (
            self._arrived is None
            and self._result_future is not None
            and self._result_future.done()
        ):
            res = self._result_future.result()
            if res is None:
                self._arrived = SkillResult(
                    reply=Reply(code=Reply.INTERNAL, message="no result"),
                    skill=self.skill,
                    success=False,
                )
            elif (
                res.status == GoalStatus.STATUS_UNKNOWN
                and self._goal is not None
                and self._goal.assumed
            ):
                self._arrived = SkillResult(
                    reply=Reply(code=Reply.BUSY, message="goal rejected by the skill server"),
                    skill=self.skill,
                    success=False,
                )
            elif res.status == GoalStatus.STATUS_UNKNOWN:  # asked after the server's result_timeout
                self._arrived = SkillResult(
                    reply=Reply(
                        code=Reply.INTERNAL,
                        message=(
                            "the skill server no longer keeps this goal's result (asked later "
                            "than its result_timeout)"
                        ),
                    ),
                    skill=self.skill,
                    success=False,
                )
            else:
                self._arrived = res.result.result
            self._drain_until = time.monotonic() + FEEDBACK_GRACE
        if self._arrived is not None:
            # The last step's feedback is published before the result, but on another topic: the
            # executor may hand over the result first. Wait (bounded) until that feedback is in.
            last = self.feedback.steps_done if self.feedback is not None else 0
            if last >= self._arrived.steps or time.monotonic() >= self._drain_until:
                self._result = self._arrived

    def poll(self, timeout: float = 0.0) -> bool:
        """Process callbacks for up to ``timeout`` s; whether the result has arrived."""
        with self.client.caller._lock:  # the caller's executor is shared with the action client
            self._advance()
            if self._result is None:
                self.client.caller.spin_once(timeout)
                self._advance()
        return self._result is not None

    def done(self) -> bool:
        return self._result is not None

    def result(self, timeout: float = 60.0) -> SkillResult:
        """Wait up to ``timeout`` s for the result (:class:`CommunicationError` if it does not
        come)."""
        end = time.monotonic() + timeout
        while not self.poll(min(0.1, max(0.0, end - time.monotonic()))):
            if time.monotonic() >= end:
                raise CommunicationError(f"skill {self.skill}: no result within {timeout:.1f} s")
        assert self._result is not None
        return self._result

    def cancel(self) -> None:
        """Ask the server to stop this skill at its next step boundary (the result reports what
        ran); from any thread. A goal not yet accepted is cancelled as soon as a later poll sees it
        accepted."""
        with self.client.caller._lock:
            self._cancel = self._cancel or "wanted"
            if self._goal_handle is None:
                self.poll(0.0)
            self._send_cancel()

    def _send_cancel(self) -> None:
        if self._cancel == "wanted" and self._goal_handle is not None and self._arrived is None:
            self._cancel = "sent"
            self._goal_handle.cancel_goal_async()


class SkillClient:
    """A facade over the skill server's services and its ``ExecuteSkill`` action, for any rclpy node
    or script.

    ``SkillClient(node)`` creates a private helper node in ``node``'s context and namespace, so
    it neither needs nor disturbs the executor that spins ``node``.
    """

    def __init__(
        self, node: Node, namespace: str | None = None, server_timeout: float = 10.0
    ) -> None:
        self.caller = ServiceCaller(
            parent=node, name=f"{node.get_name()}_skill_client", namespace=namespace
        )
        self.server_timeout = server_timeout
        self._action = action_client(
            self.caller.node, ExecuteSkill, names.SKILL_SERVER_EXECUTE_SKILL
        )

    def _call(self, srv: Any, service: str, request: Any = None, timeout: float = 10.0) -> Any:
        return self.caller.call(
            srv,
            service,
            request,
            timeout=timeout,
            discovery_timeout=min(timeout, self.server_timeout),
        )

    def wait_ready(self, timeout: float = 10.0) -> bool:
        """Whether the skill server's ``skill_server/list`` is up within ``timeout``."""
        return self.caller.wait_for(ListSkills, names.SKILL_SERVER_LIST, timeout)

    def list_skills(self, timeout: float = 10.0) -> list[str]:
        """The skills the server currently offers."""
        res = self._call(ListSkills, names.SKILL_SERVER_LIST, timeout=timeout)
        if res.reply.code != Reply.OK:
            raise CommunicationError(f"skill_server/list: {res.reply.message}")
        return list(res.list.skills)

    def execute(
        self,
        skill: str,
        budget: int = 0,
        mode: int = Execute.Request.DEFAULT,
        timeout: float = 60.0,
        feedback_cb: Callable[[Any], None] | None = None,
    ) -> SkillResult:
        """Run ``skill`` from the current state; the typed result says whether it reached its
        effect.

        Without ``feedback_cb`` this calls the ``skill_server/execute`` service; with it, the
        ``ExecuteSkill`` action, and ``feedback_cb(feedback)`` is called with the server's step
        feedback (at most every ``feedback_period`` s, a skill server parameter; the last step's
        always comes, before this returns).
        """
        if feedback_cb is not None:
            return self.execute_async(
                skill,
                budget,
                mode,
                feedback_cb=feedback_cb,
                timeout=min(timeout, self.server_timeout),
            ).result(timeout)
        res = self._call(
            Execute,
            names.SKILL_SERVER_EXECUTE,
            Execute.Request(skill=skill, budget=budget, mode=mode),
            timeout=timeout,
        )
        return res.result

    def execute_async(
        self,
        skill: str,
        budget: int = 0,
        mode: int = Execute.Request.DEFAULT,
        feedback_cb: Callable[[Any], None] | None = None,
        timeout: float = 10.0,
    ) -> SkillCall:
        """Start ``skill`` through the ``ExecuteSkill`` action and return at once (see
        :class:`SkillCall`)."""
        with self.caller._lock:
            end = time.monotonic() + timeout
            while not self._action.server_is_ready():
                if time.monotonic() >= end:
                    raise CommunicationError(
                        f"action {self.caller._full(names.SKILL_SERVER_EXECUTE_SKILL)} "
                        f"is not available (waited {timeout:.1f} s)"
                    )
                self.caller.spin_once(0.02)
            call = SkillCall(self, skill, None, feedback_cb)
            call._goal = Goal(
                self._action,
                ExecuteSkill.Goal(skill=skill, budget=budget, mode=mode),
                feedback_cb=call._on_feedback,
            )
        return call

    def propose(
        self, skill: str, mode: int = Execute.Request.DEFAULT, timeout: float = 10.0
    ) -> Any:
        """The arm ``execute`` would run now for ``skill`` (``mep_msgs/Proposal``), without
        acting."""
        res = self._call(
            Propose, names.SKILL_SERVER_PROPOSE, Propose.Request(skill=skill, mode=mode), timeout
        )
        if res.reply.code != Reply.OK:
            raise CommunicationError(f"propose {skill}: {res.reply.message}")
        return res.proposal

    def train(
        self, steps: int = 0, timeout: float = 600.0, until_learned: bool | None = None
    ) -> Any:
        """Train for ``steps`` primitive steps (0 = the server's ``train_steps``); the ``Train``
        response (its ``report.steps`` used, ``report.stopped_because``).

        ``until_learned``: True stops once learned (``steps`` the cap), False trains all the steps,
        None lets the server's parameter ``until_learned`` decide.
        """
        return self._call(
            Train, names.SKILL_SERVER_TRAIN, train_request(steps, until_learned), timeout
        )

    def cancel(self, timeout: float = 5.0) -> Any:
        """Ask the server to stop its running execution or training (the ``Cancel`` response)."""
        return self._call(Cancel, names.SKILL_SERVER_CANCEL, timeout=timeout)

    def save(self, path: str = "", timeout: float = 30.0) -> Any:
        """Save the library now (to ``path``, or the server's ``library_path``)."""
        return self._call(
            SaveLibrary, names.SKILL_SERVER_SAVE, SaveLibrary.Request(path=path), timeout
        )

    def load(self, path: str = "", timeout: float = 30.0) -> Any:
        """Replace the server's library by the file at ``path`` (or its ``library_path``)."""
        return self._call(
            LoadLibrary, names.SKILL_SERVER_LOAD, LoadLibrary.Request(path=path), timeout
        )

    def close(self) -> None:
        try:
            self._action.destroy()
        except Exception:  # shutting down a dead context
            pass
        self.caller.close()
