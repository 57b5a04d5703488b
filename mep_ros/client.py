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
    result = skills.execute("necklace_to_1", timeout=30.0,
                            feedback_cb=lambda fb: print(fb.steps_done, fb.action))
    print(result.success, result.steps, result.arm, result.reply.message)

Every reply carries a ``mep_msgs/Reply`` (``code`` constant and ``message``); a refusal is a
typed result with ``success == False``, never an exception, except when the server does not
answer at all (:class:`~mep_ros.core.errors.CommunicationError`).
"""

from __future__ import annotations

import itertools
import threading
import time
import uuid
from typing import Any, Callable

import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from unique_identifier_msgs.msg import UUID

from mep_msgs.action import ExecuteSkill
from mep_msgs.msg import Reply, SkillResult
from mep_msgs.srv import Cancel, Execute, ListSkills, LoadLibrary, Propose, SaveLibrary, Train
from mep_msgs_py import names
from mep_msgs_py.qos import EVENTS
from mep_ros.core.errors import CommunicationError

_ids = itertools.count()

#: after an action's result, how long a client waits at most for the last step's feedback (sent before it)
FEEDBACK_GRACE = 2.0

#: QoS of every mep service and service client (both ends use it). The ROS default (reliable,
#: KEEP_LAST 10) silently drops requests beyond ~10 in flight: a burst of 1,000 ``call_async``
#: calls got 22 answers and 978 never came back. A depth of 1,000 on the client's request writer
#: and the server's request reader keeps a burst of 1,000 (tested in test/reliability/test_load.py);
#: beyond that the oldest requests are dropped and their callers time out.
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)


def action_client(node: Node, action_type: Any, name: str, **kw: Any) -> ActionClient:
    """An rclpy ActionClient whose goal, result and cancel requests use :data:`SERVICE_QOS` (bursts are kept).

    Its feedback reader is as deep as the server's feedback writer (``EVENTS``, 1,000): rclpy's default
    of 10 lost the middle of a burst when the client fell behind (CI: 7 of 13 per-step feedbacks, the
    newest kept, on a loaded machine).
    """
    kw.setdefault("feedback_sub_qos_profile", EVENTS)
    return ActionClient(node, action_type, name, goal_service_qos_profile=SERVICE_QOS,
                        result_service_qos_profile=SERVICE_QOS, cancel_service_qos_profile=SERVICE_QOS, **kw)


def train_request(steps: int = 0, until_learned: bool | None = None) -> Any:
    """A ``Train`` request: ``steps`` (0 = the server's ``train_steps``) and its stop rule (``until_learned``
    True: stop once learned, ``steps`` the cap; False: all the steps; None: the server's parameter decides)."""
    stop = (Train.Request.DEFAULT if until_learned is None else
            Train.Request.UNTIL_LEARNED if until_learned else Train.Request.FIXED)
    return Train.Request(steps=int(steps), stop=stop)


#: a goal whose response has not come within this many seconds is sent again, same goal id (the wait doubles)
GOAL_RESEND = 1.0


class Goal:
    """One action goal, sent so that a lost goal response is not a lost goal.

    A server that has not yet matched a new client's response reader drops its response (Fast DDS
    waits 100 ms, then logs ``failed to send response (timeout): client will not receive response``)
    while the goal runs: CI lost the first of 200 goals sent right after ``server_is_ready()``, and
    under 5 % packet loss such a match can lag by seconds. So the request is sent again with the
    same goal id when no response came within ``resend`` s (then 2x, 4x ...). A server that already
    has the goal rejects the copy (rclpy refuses a known id), so a rejection after a copy was sent is
    settled by asking for the goal's result: :attr:`assumed` is set and a ``STATUS_UNKNOWN`` result
    means the server never had it. Drive the node's executor and call :meth:`poll` until it is True.
    """

    def __init__(self, client: ActionClient, goal: Any, feedback_cb: Callable[[Any], None] | None = None,
                 resend: float = GOAL_RESEND, goal_id: UUID | None = None) -> None:
        self.client, self.goal, self.feedback_cb = client, goal, feedback_cb
        self.goal_id = goal_id if goal_id is not None else UUID(uuid=list(uuid.uuid4().bytes))
        self.handle: ClientGoalHandle | None = None  #: the accepted goal's handle (its result, its cancel)
        self.rejected = False
        self.assumed = False  #: accepted only by inference (every answer was to a copy): see the class text
        self.sent = 0
        self._wait = resend
        self._futures: list[Any] = []
        self._send()

    def _send(self) -> None:
        self._futures.append(self.client.send_goal_async(self.goal, self.feedback_cb, goal_uuid=self.goal_id))
        self.sent += 1
        self._next = time.monotonic() + self._wait
        self._wait *= 2

    def poll(self) -> bool:
        """Whether the goal is settled (:attr:`handle` set, or :attr:`rejected`); sends a copy when due."""
        if self.handle is not None or self.rejected:
            return True
        answers = [f.result() for f in self._futures if f.done()]
        for gh in answers:
            if gh is not None and gh.accepted:
                self.handle = gh
                return True
        if answers and self.sent == 1:
            self.rejected = True
        elif answers:  # a copy was rejected: the server has the goal (its answer to the first was lost) or refused it
            response = self.client._action_type.Impl.SendGoalService.Response(accepted=True)  # noqa: SLF001
            self.handle, self.assumed = ClientGoalHandle(self.client, self.goal_id, response), True
        elif time.monotonic() >= self._next:
            self._send()
        return self.handle is not None or self.rejected


class ServiceCaller:
    """Call typed services synchronously with timeouts, on a private node and executor.

    Thread-safe, and calls from several threads run side by side: a call holds no lock while it
    waits, only while it spins the private executor (at most 0.1 s at a time), and whichever thread
    spins delivers every thread's answers (a long ``train`` on one thread does not hold up a ``list``
    on another). ``close()`` destroys the helper node.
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
        self._clients_lock = threading.Lock()
        # one thread at a time spins the executor (and touches an ActionClient, which rclpy does not lock)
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
            raise CommunicationError(f"service {self._full(service)}: already used as {cli.srv_type.__name__}")
        return cli

    def spin_once(self, timeout: float) -> None:
        """Process callbacks for up to ``timeout`` s; if another thread is spinning, wait (that long at most) instead."""
        got = self._lock.acquire(timeout=timeout) if timeout > 0 else self._lock.acquire(blocking=False)
        if got:
            try:
                self.executor.spin_once(timeout_sec=timeout)
            except Exception:
                if self.context_ok():
                    raise
                # rclpy raises RCLError / ExternalShutdownException when the context ends mid-spin (Ctrl-C)
                raise CommunicationError(f"{self.node.get_fully_qualified_name()}: the ROS context was shut down "
                                         f"during a call") from None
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
        """Create the clients of ``(srv_type, service)`` pairs now, so discovery is long done at their first call.

        A server drops its response to a client whose response reader it has not matched yet (see
        :class:`Goal`); a client made at its first call (a save at the end of a training) meets that.
        """
        for srv_type, service in services:
            self.client(srv_type, service)

    def call(self, srv_type: Any, service: str, request: Any = None, timeout: float = 10.0,
             discovery_timeout: float | None = None, cancel: Callable[[], bool] | None = None,
             resend: float | None = None) -> Any:
        """Call ``service`` with ``request`` (default: an empty one) and return its response.

        :class:`CommunicationError` when the server does not appear or answer in time.

        ``discovery_timeout`` (default: ``timeout``) bounds the wait for the server to appear;
        ``cancel`` (polled) abandons the wait early. ``resend`` (for requests that are safe to repeat:
        a list, a save, an observation) sends the request again when no answer came within ``resend``
        s (then 2x, 4x ...): the first answer wins, so a response lost to discovery costs seconds, not
        the whole timeout.
        """
        cli = self.client(srv_type, service)
        start = time.monotonic()
        dt = timeout if discovery_timeout is None else discovery_timeout
        if not cli.service_is_ready() and not self.wait_for(srv_type, service, dt):
            raise CommunicationError(f"service {self._full(service)} is not available (waited {dt:.1f} s)")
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
                    raise CommunicationError(f"service {self._full(service)} did not answer within {timeout:.1f} s")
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
            except Exception:  # noqa: BLE001 - shutting down a dead context
                pass
            try:
                self.node.destroy_node()
            except Exception:  # noqa: BLE001
                pass


class SkillCall:
    """A skill running through the ``ExecuteSkill`` action: poll it, read its feedback, cancel it.

    Made by :meth:`SkillClient.execute_async`; :meth:`poll` drives the client's private executor
    (so it works from a behaviour tree's tick), :attr:`feedback` is the latest feedback.
    """

    def __init__(self, client: "SkillClient", skill: str, goal: Goal | None,
                 feedback_cb: Callable[[Any], None] | None) -> None:
        self.client, self.skill = client, skill
        self._goal: Goal | None = goal
        self._goal_handle: Any = None
        self._result_future: Any = None
        self._result: SkillResult | None = None
        self._arrived: SkillResult | None = None  # the result, held until the last step's feedback is in
        self._drain_until = 0.0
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
                self._result = SkillResult(reply=Reply(code=Reply.BUSY, message="goal rejected by the skill server"),
                                           skill=self.skill, success=False)
                return
            self._goal_handle = self._goal.handle
            self._result_future = self._goal_handle.get_result_async()
        if self._arrived is None and self._result_future is not None and self._result_future.done():
            res = self._result_future.result()
            if res is None:
                self._arrived = SkillResult(reply=Reply(code=Reply.INTERNAL, message="no result"), skill=self.skill,
                                            success=False)
            elif res.status == GoalStatus.STATUS_UNKNOWN and self._goal is not None and self._goal.assumed:
                self._arrived = SkillResult(reply=Reply(code=Reply.BUSY, message="goal rejected by the skill server"),
                                            skill=self.skill, success=False)
            elif res.status == GoalStatus.STATUS_UNKNOWN:  # asked after the server's result_timeout
                self._arrived = SkillResult(reply=Reply(code=Reply.INTERNAL, message=(
                    "the skill server no longer keeps this goal's result (asked later than its result_timeout)")),
                    skill=self.skill, success=False)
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
        with self.client.caller._lock:  # noqa: SLF001 - the caller's executor is shared with the action client
            self._advance()
            if self._result is None:
                self.client.caller.spin_once(timeout)
                self._advance()
        return self._result is not None

    def done(self) -> bool:
        return self._result is not None

    def result(self, timeout: float = 60.0) -> SkillResult:
        """Wait up to ``timeout`` s for the result (:class:`CommunicationError` if it does not come)."""
        end = time.monotonic() + timeout
        while not self.poll(min(0.1, max(0.0, end - time.monotonic()))):
            if time.monotonic() >= end:
                raise CommunicationError(f"skill {self.skill}: no result within {timeout:.1f} s")
        assert self._result is not None
        return self._result

    def cancel(self) -> None:
        """Ask the server to stop this skill at its next step boundary (the result reports what ran)."""
        if self._goal_handle is None:
            self.poll(0.0)
        if self._goal_handle is not None and self._arrived is None:
            self._goal_handle.cancel_goal_async()


class SkillClient:
    """A facade over the skill server's services and its ``ExecuteSkill`` action, for any rclpy node or script.

    ``SkillClient(node)`` creates a private helper node in ``node``'s context and namespace, so
    it neither needs nor disturbs the executor that spins ``node``.
    """

    def __init__(self, node: Node, namespace: str | None = None, server_timeout: float = 10.0) -> None:
        self.caller = ServiceCaller(parent=node, name=f"{node.get_name()}_skill_client", namespace=namespace)
        self.server_timeout = server_timeout
        self._action = action_client(self.caller.node, ExecuteSkill, names.SKILL_SERVER_EXECUTE_SKILL)

    def _call(self, srv: Any, service: str, request: Any = None, timeout: float = 10.0) -> Any:
        return self.caller.call(srv, service, request, timeout=timeout,
                                discovery_timeout=min(timeout, self.server_timeout))

    def wait_ready(self, timeout: float = 10.0) -> bool:
        """Whether the skill server's ``skill_server/list`` is up within ``timeout``."""
        return self.caller.wait_for(ListSkills, names.SKILL_SERVER_LIST, timeout)

    def list_skills(self, timeout: float = 10.0) -> list[str]:
        """The skills the server currently offers."""
        res = self._call(ListSkills, names.SKILL_SERVER_LIST, timeout=timeout)
        if res.reply.code != Reply.OK:
            raise CommunicationError(f"skill_server/list: {res.reply.message}")
        return list(res.list.skills)

    def execute(self, skill: str, budget: int = 0, mode: int = Execute.Request.DEFAULT, timeout: float = 60.0,
                feedback_cb: Callable[[Any], None] | None = None) -> SkillResult:
        """Run ``skill`` from the current state; the typed result says whether it reached its effect.

        Without ``feedback_cb`` this calls the ``skill_server/execute`` service; with it, the
        ``ExecuteSkill`` action, and ``feedback_cb(feedback)`` is called with the server's step feedback
        (at most every ``feedback_period`` s, a skill server parameter; the last step's always comes, before
        this returns).
        """
        if feedback_cb is not None:
            return self.execute_async(skill, budget, mode, feedback_cb=feedback_cb,
                                      timeout=min(timeout, self.server_timeout)).result(timeout)
        res = self._call(Execute, names.SKILL_SERVER_EXECUTE, Execute.Request(skill=skill, budget=budget, mode=mode),
                         timeout=timeout)
        return res.result

    def execute_async(self, skill: str, budget: int = 0, mode: int = Execute.Request.DEFAULT,
                      feedback_cb: Callable[[Any], None] | None = None, timeout: float = 10.0) -> SkillCall:
        """Start ``skill`` through the ``ExecuteSkill`` action and return at once (see :class:`SkillCall`)."""
        with self.caller._lock:  # noqa: SLF001
            end = time.monotonic() + timeout
            while not self._action.server_is_ready():
                if time.monotonic() >= end:
                    raise CommunicationError(f"action {self.caller._full(names.SKILL_SERVER_EXECUTE_SKILL)} "  # noqa: SLF001
                                             f"is not available (waited {timeout:.1f} s)")
                self.caller.spin_once(0.02)
            call = SkillCall(self, skill, None, feedback_cb)
            call._goal = Goal(self._action, ExecuteSkill.Goal(skill=skill, budget=budget, mode=mode),  # noqa: SLF001
                              feedback_cb=call._on_feedback)  # noqa: SLF001
        return call

    def propose(self, skill: str, mode: int = Execute.Request.DEFAULT, timeout: float = 10.0) -> Any:
        """The arm ``execute`` would run now for ``skill`` (``mep_msgs/Proposal``), without acting."""
        res = self._call(Propose, names.SKILL_SERVER_PROPOSE, Propose.Request(skill=skill, mode=mode), timeout)
        if res.reply.code != Reply.OK:
            raise CommunicationError(f"propose {skill}: {res.reply.message}")
        return res.proposal

    def train(self, steps: int = 0, timeout: float = 600.0, until_learned: bool | None = None) -> Any:
        """Train for ``steps`` primitive steps (0 = the server's ``train_steps``); the ``Train`` response (its
        ``report.steps`` used, ``report.stopped_because``).

        ``until_learned``: True stops once learned (``steps`` the cap), False trains all the steps, None lets the
        server's parameter ``until_learned`` decide.
        """
        return self._call(Train, names.SKILL_SERVER_TRAIN, train_request(steps, until_learned), timeout)

    def cancel(self, timeout: float = 5.0) -> Any:
        """Ask the server to stop its running execution or training (the ``Cancel`` response)."""
        return self._call(Cancel, names.SKILL_SERVER_CANCEL, timeout=timeout)

    def save(self, path: str = "", timeout: float = 30.0) -> Any:
        """Save the library now (to ``path``, or the server's ``library_path``)."""
        return self._call(SaveLibrary, names.SKILL_SERVER_SAVE, SaveLibrary.Request(path=path), timeout)

    def load(self, path: str = "", timeout: float = 30.0) -> Any:
        """Replace the server's library by the file at ``path`` (or its ``library_path``)."""
        return self._call(LoadLibrary, names.SKILL_SERVER_LOAD, LoadLibrary.Request(path=path), timeout)

    def close(self) -> None:
        try:
            self._action.destroy()
        except Exception:  # noqa: BLE001 - shutting down a dead context
            pass
        self.caller.close()
