"""The robot side of the bridge on a node: feature subscriptions, guarded calls of the robot,
readback.

:class:`RobotLink` lives on a node with a robot checked by
:func:`~mep_ros.ros.robot.resolve.resolve` (importable from here too, as the robot bridge does): one
subscription per feature topic feeding a :class:`~mep_ros.core.robot_state.FeatureBoard`, one client
per robot service or action, and :meth:`RobotLink.act`, a coroutine for the node's executor that
refuses (stale feature, guard, unknown action) without calling the robot, else calls it with its
timeout and reads the state back: once every feature has a message newer than the call's end and the
known effect shows, or the settle time has passed. Everything runs on one executor thread; waits are
futures completed by subscriptions and timers, never sleeps.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from mep_ros.core.robot_spec import ActionSpec, CallSpec
from mep_ros.core.robot_state import FeatureBoard, guard_reason
from mep_ros.ros.robot.resolve import ResolvedCall, ResolvedRobot, resolve

_STATUS = {
    GoalStatus.STATUS_UNKNOWN: "unknown",
    GoalStatus.STATUS_ACCEPTED: "accepted",
    GoalStatus.STATUS_EXECUTING: "executing",
    GoalStatus.STATUS_CANCELING: "canceling",
    GoalStatus.STATUS_SUCCEEDED: "succeeded",
    GoalStatus.STATUS_CANCELED: "canceled",
    GoalStatus.STATUS_ABORTED: "aborted",
}


def _feature_qos(latched: bool) -> QoSProfile:
    """Best-effort depth 10 (matches reliable and best-effort sensor publishers), or the latched
    profile."""
    if latched:
        return QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
    return QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE
    )


@dataclass
class Outcome:
    """What one act (or reset) did: the reply code, why, and the states around it."""

    code: int  #: a mep_msgs/Reply code
    message: str
    executed: bool  #: the robot received a command (a transition happened)
    before: int = 0
    after: int = 0
    seconds: float = 0.0  #: wall time of the robot call and the readback


class RobotLink:
    """The robot's topics, services and actions on ``node``: the state as features, guarded calls,
    readback."""

    def __init__(
        self, node: Node, robot: ResolvedRobot, clock: Callable[[], float] = time.monotonic
    ) -> None:
        from mep_msgs.msg import Reply

        self.R = Reply
        self.node, self.robot, self.spec, self.clock = node, robot, robot.spec, clock
        self.group = ReentrantCallbackGroup()
        self.board = FeatureBoard(self.spec.features)
        self.waiters: list[tuple[Callable[[], bool], Future]] = []
        self.bad: dict[int, str] = {}  #: feature -> why its last message could not be read
        by_topic: dict[str, list[int]] = {}
        for i, f in enumerate(self.spec.features):
            by_topic.setdefault(f.topic, []).append(i)
        self.subscriptions = [
            node.create_subscription(
                robot.topic_types[t],
                t,
                self._on_message(idx),
                _feature_qos(any(self.spec.features[i].latched for i in idx)),
                callback_group=self.group,
            )
            for t, idx in by_topic.items()
        ]
        self.clients: dict[tuple[str, str], Any] = {}
        for rc in robot.calls + ([robot.reset] if robot.reset else []):
            key = (rc.spec.kind, rc.spec.name)
            if key not in self.clients:
                if rc.spec.kind == "service":
                    self.clients[key] = node.create_client(
                        rc.cls, rc.spec.name, callback_group=self.group
                    )
                else:
                    self.clients[key] = ActionClient(
                        node, rc.cls, rc.spec.name, callback_group=self.group
                    )
        self.calls = {"service": 0, "action": 0}

    # ------------------------------------------------------------ features
    def _on_message(self, indices: Sequence[int]) -> Callable[[Any], None]:
        features, getters = self.spec.features, self.robot.getters

        def on_message(msg: Any) -> None:
            now = self.clock()
            for i in indices:
                try:
                    value = features[i].predicate(getters[i](msg))
                except (AttributeError, IndexError, TypeError, ValueError) as e:
                    self.bad[i] = (
                        f"{features[i].field_text} unreadable in the last message "
                        f"({type(e).__name__}: {e})"
                    )
                    continue
                self.bad.pop(i, None)
                self.board.update(i, value, now)
            self._wake()

        return on_message

    def _wake(self) -> None:
        for pred, fut in list(self.waiters):
            if not fut.done() and pred():
                fut.set_result(True)

    def stale(self) -> list[str]:
        """Why the state is unknown now (empty: every feature is fresh)."""
        out = self.board.stale(self.clock())
        for i, why in self.bad.items():
            name = self.spec.features[i].name
            out = [s for s in out if not s.startswith(f"feature {name!r}")] + [
                f"feature {name!r}: {why}"
            ]
        return out

    def state(self) -> int:
        return self.board.bits()

    # ------------------------------------------------------------ waiting
    def _future(self) -> Future:
        fut = Future(executor=self.node.executor)
        fut.add_done_callback(lambda _f: None)  # makes set_result wake the executor
        return fut

    async def until(self, pred: Callable[[], bool], timeout: float, poll: float = 0.0) -> bool:
        """Wait until ``pred()`` holds after a feature message (or every ``poll`` s), or ``timeout``
        seconds."""
        if pred():
            return True
        if timeout <= 0:
            return False
        fut = self._future()
        entry = (pred, fut)
        self.waiters.append(entry)
        timers = [
            self.node.create_timer(
                timeout, lambda: fut.done() or fut.set_result(False), callback_group=self.group
            )
        ]
        if poll > 0:
            timers.append(self.node.create_timer(poll, self._wake, callback_group=self.group))
        try:
            return bool(await fut)
        finally:
            for t in timers:
                t.cancel()
                self.node.destroy_timer(t)
            self.waiters.remove(entry)

    async def _within(self, inner: Future, timeout: float) -> bool:
        """Wait until ``inner`` is done (True) or ``timeout`` seconds passed (False)."""
        if inner.done():
            return True
        fut = self._future()
        inner.add_done_callback(lambda _f: fut.done() or fut.set_result(True))
        timer = self.node.create_timer(
            max(timeout, 1e-3),
            lambda: fut.done() or fut.set_result(False),
            callback_group=self.group,
        )
        try:
            return bool(await fut)
        finally:
            timer.cancel()
            self.node.destroy_timer(timer)

    # ------------------------------------------------------------ calls
    def ready(self, call: CallSpec) -> bool:
        """Whether the robot's service or action server of ``call`` is up now."""
        c = self.clients[(call.kind, call.name)]
        return bool(c.service_is_ready() if call.kind == "service" else c.server_is_ready())

    async def call(self, rc: ResolvedCall, t_end: float | None = None) -> tuple[bool | None, str]:
        """Call the robot once: (True: done, False: the robot says it failed, None: no answer in
        time), and why."""
        spec = rc.spec
        client = self.clients[(spec.kind, spec.name)]
        t_end = self.clock() + spec.timeout if t_end is None else t_end
        if spec.kind == "service":
            self.calls["service"] += 1
            fut = client.call_async(copy.copy(rc.request))
            if not await self._within(fut, t_end - self.clock()):
                client.remove_pending_request(fut)
                return None, f"service {spec.name} did not answer within {spec.timeout:g} s"
            response = fut.result()
            if response is None:
                return None, f"service {spec.name} returned no response"
            return self._judge(rc, response, f"service {spec.name}")
        self.calls["action"] += 1
        gfut = client.send_goal_async(copy.copy(rc.request))
        if not await self._within(gfut, t_end - self.clock()):
            return (
                None,
                f"action {spec.name} did not accept or reject the goal within {spec.timeout:g} s",
            )
        handle = gfut.result()
        if handle is None or not handle.accepted:
            return False, f"action {spec.name} rejected the goal"
        rfut = handle.get_result_async()
        if not await self._within(rfut, t_end - self.clock()):
            handle.cancel_goal_async()
            return (
                None,
                f"action {spec.name} did not finish within {spec.timeout:g} s (goal cancelled)",
            )
        wrapped = rfut.result()
        status = int(getattr(wrapped, "status", 0))
        if status != GoalStatus.STATUS_SUCCEEDED:
            return False, f"action {spec.name} ended {_STATUS.get(status, status)}"
        return self._judge(rc, wrapped.result, f"action {spec.name}")

    @staticmethod
    def _judge(rc: ResolvedCall, response: Any, what: str) -> tuple[bool, str]:
        if rc.success is None:
            return True, ""
        try:
            ok = bool(rc.success(response))
        except (AttributeError, IndexError) as e:
            return False, f"{what}: cannot read {rc.spec.success_field} ({e})"
        if ok:
            return True, ""
        text = str(getattr(response, "message", "") or "")[:200]
        return False, f"{what}: {rc.spec.success_field} is false" + (f" ({text})" if text else "")

    async def readback(
        self, since: float, settle: float, effect: Callable[[int], bool] | None
    ) -> tuple[int, str]:
        """The state after a call that ended at ``since``: every feature newer than ``since`` and
        ``effect`` holding, or ``settle`` seconds passed (then the fresh state as it is). '' or why
        it is unknown."""
        board = self.board

        def done() -> bool:
            return board.fresh_since(since) and (effect is None or effect(board.bits()))

        await self.until(done, settle)
        if not board.fresh_since(since):
            limit = max(f.stale_after for f in self.spec.features)
            if not await self.until(lambda: board.fresh_since(since), limit):
                old = [
                    f.name
                    for f, t in zip(self.spec.features, board.stamps)
                    if t is None or t < since
                ]
                return (
                    board.bits(),
                    f"no fresh reading of {', '.join(old)} after the call (within {limit:g} s)",
                )
        return board.bits(), ""

    async def act(self, index: int) -> Outcome:
        """One guarded primitive action on the robot (see the module docstring)."""
        R = self.R
        t0 = self.clock()
        a: ActionSpec = self.spec.actions[index]
        rc = self.robot.calls[index]
        before = self.state()
        stale = self.stale()
        if stale:
            return Outcome(
                R.REFUSED,
                f"{a.name} refused: the state is unknown: {'; '.join(stale)}",
                False,
                before,
                before,
            )
        why = guard_reason(a, before, self.spec.feature_names)
        if why:
            return Outcome(R.REFUSED, f"{a.name} refused: {why}", False, before, before)
        t_end = t0 + a.call.timeout
        if not await self.until(lambda: self.ready(a.call), a.call.timeout, poll=0.05):
            return Outcome(
                R.WORLD_ERROR,
                f"{a.name} not sent: the robot's {a.call.kind} {a.call.name} is not "
                f"available (waited {a.call.timeout:g} s)",
                False,
                before,
                before,
            )
        ok, why = await self.call(rc, t_end)
        since = self.clock()
        after, unknown = await self.readback(since, a.call.settle, a.effect_holds if ok else None)
        seconds = self.clock() - t0
        if ok is None:
            return Outcome(R.WORLD_ERROR, f"{a.name}: {why}", True, before, after, seconds)
        if unknown:
            return Outcome(R.WORLD_ERROR, f"{a.name}: {unknown}", True, before, after, seconds)
        if ok is False:
            return Outcome(
                R.OK, f"{a.name}: the robot reports failure: {why}", True, before, after, seconds
            )
        msg = (
            ""
            if a.effect_holds(after)
            else f"{a.name}: the known effect did not show within {a.call.settle:g} s"
        )
        return Outcome(R.OK, msg, True, before, after, seconds)

    async def reset(self) -> Outcome:
        """Bring the robot to its start state (the reset call, or the reset actions in order)."""
        R = self.R
        t0 = self.clock()
        before = self.state()
        spec = self.spec.reset
        if spec.none:
            return Outcome(
                R.CONFIG,
                f"robot {self.spec.name!r} declares no reset ({self.spec.source}): "
                "training runs without resets",
                False,
                before,
                before,
            )
        if spec.call is not None:
            rc = self.robot.reset
            if not await self.until(lambda: self.ready(spec.call), spec.call.timeout, poll=0.05):
                return Outcome(
                    R.WORLD_ERROR,
                    f"reset not sent: the robot's {spec.call.kind} {spec.call.name} is "
                    f"not available (waited {spec.call.timeout:g} s)",
                    False,
                    before,
                    before,
                )
            ok, why = await self.call(rc, t0 + spec.call.timeout)
            after, unknown = await self.readback(self.clock(), spec.call.settle, None)
            if ok is not True or unknown:
                return Outcome(
                    R.WORLD_ERROR,
                    f"reset failed: {why or unknown}",
                    True,
                    before,
                    after,
                    self.clock() - t0,
                )
            return Outcome(R.OK, "", True, before, after, self.clock() - t0)
        after = before
        for i in spec.actions:
            out = await self.act(i)
            if out.code != R.OK:
                return Outcome(
                    out.code,
                    f"reset: {out.message}",
                    out.executed,
                    before,
                    out.after,
                    self.clock() - t0,
                )
            after = out.after
        return Outcome(R.OK, "", True, before, after, self.clock() - t0)

    def destroy(self) -> None:
        for c in self.clients.values():
            c.destroy()
        for s in self.subscriptions:
            self.node.destroy_subscription(s)


__all__ = ["Outcome", "RobotLink", "resolve"]
