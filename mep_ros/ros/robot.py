"""The robot side of the bridge: interface types by name, field paths, feature subscriptions, guarded calls, readback.

:func:`resolve` checks a validated :class:`~mep_ros.core.robot_spec.RobotSpec` against the installed
interfaces (every type imported by name, every field path walked through the type, every constant
request field set) and raises :class:`~mep_ros.core.robot_file.RobotFileError` naming the file,
the entry and the field. :class:`RobotLink` then lives on a node: one subscription per feature
topic feeding a :class:`~mep_ros.core.robot_state.FeatureBoard`, one client per robot service or
action, and :meth:`RobotLink.act`, a coroutine for the node's executor that refuses (stale
feature, guard, unknown action) without calling the robot, else calls it with its timeout and reads
the state back: once every feature has a message newer than the call's end and the known effect
shows, or the settle time has passed. Everything runs on one executor thread; waits are futures
completed by subscriptions and timers, never sleeps.
"""

from __future__ import annotations

import copy
import re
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

from mep_ros.core.robot_file import RobotFileError
from mep_ros.core.robot_spec import ActionSpec, CallSpec, RobotSpec
from mep_ros.core.robot_state import FeatureBoard, guard_reason
from mep_ros.ros.interfaces import interface_class

Path = tuple[tuple[str, tuple[int, ...]], ...]

_STATUS = {GoalStatus.STATUS_UNKNOWN: "unknown", GoalStatus.STATUS_ACCEPTED: "accepted",
           GoalStatus.STATUS_EXECUTING: "executing", GoalStatus.STATUS_CANCELING: "canceling",
           GoalStatus.STATUS_SUCCEEDED: "succeeded", GoalStatus.STATUS_CANCELED: "canceled",
           GoalStatus.STATUS_ABORTED: "aborted"}
_SEQ = re.compile(r"^sequence<(.+?)(?:,\s*(\d+))?>$")
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")
_PRIMITIVES = {"boolean", "byte", "char", "float", "double", "int8", "uint8", "int16", "uint16", "int32", "uint32",
               "int64", "uint64", "octet", "string", "wstring"}


# ------------------------------------------------------------------------------------- types
def import_type(name: str, where: str) -> Any:
    """The class of interface type ``pkg/msg/Type`` (``srv``, ``action``); RobotFileError naming ``where``."""
    pkg, kind, typ = name.split("/")
    try:
        cls = interface_class(pkg, kind, typ, parts=False)
    except ImportError:
        raise RobotFileError(f"{where}: type {name!r} is not installed (no Python module {pkg}.{kind}; "
                             f"install the package that provides {pkg})") from None
    except AttributeError:
        raise RobotFileError(f"{where}: type {name!r} is not installed ({pkg}.{kind} has no {typ})") from None
    need = {"msg": ("get_fields_and_field_types",), "srv": ("Request", "Response"),
            "action": ("Goal", "Result", "Feedback")}[kind]
    if not all(hasattr(cls, a) for a in need):
        raise RobotFileError(f"{where}: {name!r} is not a ROS {kind} type")
    return cls


def _nested(t: str) -> str:
    """``std_msgs/Header`` -> ``std_msgs/msg/Header`` (the rosidl field type of a nested message)."""
    parts = t.split("/")
    return f"{parts[0]}/msg/{parts[-1]}"


def walk_path(cls: Any, path: Path, text: str, type_name: str, where: str) -> str:
    """Check ``path`` through message class ``cls``; the leaf's rosidl type (RobotFileError naming ``where``)."""
    current, shown = cls, type_name
    t = ""
    for k, (attr, indices) in enumerate(path):
        fields = current.get_fields_and_field_types()
        if attr not in fields:
            raise RobotFileError(f"{where}: bad field path {text!r}: {shown} has no field {attr!r} "
                                 f"(fields: {', '.join(fields) or 'none'})")
        t = fields[attr]
        for i in indices:
            m, a = _SEQ.match(t), _ARRAY.match(t)
            if m:
                t = m.group(1)
            elif a:
                if i >= int(a.group(2)):
                    raise RobotFileError(f"{where}: bad field path {text!r}: index {i} out of {attr} ({t})")
                t = a.group(1)
            else:
                raise RobotFileError(f"{where}: bad field path {text!r}: {attr} is a {t}, not a sequence or array")
        if k < len(path) - 1:
            base = re.sub(r"<\d+>$", "", t)
            if "/" not in base:
                raise RobotFileError(f"{where}: bad field path {text!r}: {attr} is a {t}, it has no fields")
            current, shown = import_type(_nested(base), where), _nested(base)
    return t


def _is_primitive(t: str) -> bool:
    return re.sub(r"<\d+>$", "", t) in _PRIMITIVES


def getter(path: Path) -> Callable[[Any], Any]:
    """A function reading ``path`` out of a message (raises AttributeError/IndexError when the message lacks it)."""
    def get(msg: Any) -> Any:
        v = msg
        for attr, indices in path:
            v = getattr(v, attr)
            for i in indices:
                v = v[i]
        return v
    return get


def _set(obj: Any, path: Path, value: Any) -> None:
    *head, (attr, indices) = path
    for a, idx in head:
        obj = getattr(obj, a)
        for i in idx:
            obj = obj[i]
    if indices:
        seq = getattr(obj, attr)
        for i in indices[:-1]:
            seq = seq[i]
        seq[indices[-1]] = value
    else:
        setattr(obj, attr, value)


_INT_BITS = {"int8": (True, 8), "uint8": (False, 8), "int16": (True, 16), "uint16": (False, 16), "int32": (True, 32),
             "uint32": (False, 32), "int64": (True, 64), "uint64": (False, 64), "byte": (False, 8),
             "octet": (False, 8), "char": (False, 8)}


def _misfit(t: str, value: Any) -> str:
    """Why ``value`` cannot go into a field of rosidl type ``t`` ('' if it fits)."""
    base = re.sub(r"<\d+>$", "", t)
    m, a = _SEQ.match(t), _ARRAY.match(t)
    if m or a:
        if not isinstance(value, list):
            return f"the field is a {t}: expected a list"
        return next((w for w in (_misfit((m or a).group(1), v) for v in value) if w), "")
    if base == "boolean":
        return "" if isinstance(value, bool) else "the field is a boolean: expected true or false"
    if base in ("float", "double"):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        return "" if ok else f"the field is a {base}: expected a number"
    if base in _INT_BITS:
        if isinstance(value, bool) or not isinstance(value, int):
            return f"the field is an {base}: expected an integer"
        signed, bits = _INT_BITS[base]
        lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
        return "" if lo <= value <= hi else f"the field is an {base}: {value} is outside [{lo}, {hi}]"
    if base in ("string", "wstring"):
        return "" if isinstance(value, str) else f"the field is a {base}: expected text"
    return f"the field is a {t}: set its fields one by one (e.g. {base.split('/')[-1].lower()}.x: 1)"


def build_request(cls: Any, constants: dict[str, Any], type_name: str, where: str) -> Any:
    """An instance of ``cls`` with the constant fields set (types checked by rclpy; RobotFileError naming the field)."""
    from mep_ros.core.robot_file import parse_field_path

    msg = cls()
    for key, value in constants.items():
        path = parse_field_path(key, f"{where}.{key}")
        leaf = walk_path(cls, path, key, type_name, f"{where}.{key}")
        why = _misfit(leaf, value)
        if why:
            raise RobotFileError(f"{where}.{key}: cannot set {key} of {type_name} to {value!r}: {why}")
        try:
            _set(msg, path, value)
        except (AssertionError, TypeError, ValueError, IndexError) as e:
            detail = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise RobotFileError(f"{where}.{key}: cannot set {key} of {type_name} to {value!r}: {detail}") from None
    return msg


@dataclass
class ResolvedCall:
    """A call with its imported type, its ready request (or goal) and its success reader."""

    spec: CallSpec
    cls: Any
    request: Any
    success: Callable[[Any], Any] | None


@dataclass
class ResolvedRobot:
    """A robot file checked against the installed interfaces."""

    spec: RobotSpec
    topic_types: dict[str, Any]
    getters: list[Callable[[Any], Any]]
    calls: list[ResolvedCall]          #: per action
    reset: ResolvedCall | None


def _resolve_call(call: CallSpec, where: str) -> ResolvedCall:
    cls = import_type(call.type, f"{where}.type")
    if call.kind == "service":
        req_cls, res_cls, req_key = cls.Request, cls.Response, "request"
    else:
        req_cls, res_cls, req_key = cls.Goal, cls.Result, "goal"
    request = build_request(req_cls, dict(call.request), call.type, f"{where}.{req_key}")
    success = None
    if call.success_path:
        what = "response" if call.kind == "service" else "result"
        walk_path(res_cls, call.success_path, call.success_field, f"{call.type} {what}", f"{where}.success_field")
        success = getter(call.success_path)
    return ResolvedCall(call, cls, request, success)


def resolve(spec: RobotSpec) -> ResolvedRobot:
    """Import every type of ``spec``, check its field paths and constants (RobotFileError naming file, entry, field)."""
    src = spec.source
    topic_types: dict[str, Any] = {}
    topic_first: dict[str, str] = {}
    getters = []
    for f in spec.features:
        where = f"{src}: feature {f.name!r}"
        cls = import_type(f.type, f"{where}.type")
        if f.topic in topic_types and topic_first[f.topic] != f.type:
            raise RobotFileError(f"{where}.type: topic {f.topic} is read as {topic_first[f.topic]} by another feature; "
                                 f"one topic has one type")
        topic_types[f.topic], topic_first[f.topic] = cls, f.type
        leaf = walk_path(cls, f.field, f.field_text, f.type, f"{where}.field")
        if not _is_primitive(leaf):
            raise RobotFileError(f"{where}.field: {f.field_text!r} is a {leaf}; a feature reads one value "
                                 f"(index a sequence, e.g. {f.field_text}[0], or name a field of the message)")
        if f.predicate.op in (">", ">=", "<", "<=", "between") and leaf in ("string", "wstring", "boolean"):
            raise RobotFileError(f"{where}.predicate: {f.predicate} compares numbers but {f.field_text!r} is a {leaf}")
        getters.append(getter(f.field))
    calls = [_resolve_call(a.call, f"{src}: action {a.name!r}") for a in spec.actions]
    reset = _resolve_call(spec.reset.call, f"{src}: reset") if spec.reset.call is not None else None
    return ResolvedRobot(spec, topic_types, getters, calls, reset)


# ------------------------------------------------------------------------------------- the link
def _feature_qos(latched: bool) -> QoSProfile:
    """Best-effort depth 10 (matches reliable and best-effort sensor publishers), or the latched profile."""
    if latched:
        return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


@dataclass
class Outcome:
    """What one act (or reset) did: the reply code, why, and the states around it."""

    code: int            #: a mep_msgs/Reply code
    message: str
    executed: bool       #: the robot received a command (a transition happened)
    before: int = 0
    after: int = 0
    seconds: float = 0.0  #: wall time of the robot call and the readback


class RobotLink:
    """The robot's topics, services and actions on ``node``: the state as features, guarded calls, readback."""

    def __init__(self, node: Node, robot: ResolvedRobot, clock: Callable[[], float] = time.monotonic) -> None:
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
        self.subscriptions = [node.create_subscription(robot.topic_types[t], t, self._on_message(idx),
                                                       _feature_qos(any(self.spec.features[i].latched for i in idx)),
                                                       callback_group=self.group)
                              for t, idx in by_topic.items()]
        self.clients: dict[tuple[str, str], Any] = {}
        for rc in robot.calls + ([robot.reset] if robot.reset else []):
            key = (rc.spec.kind, rc.spec.name)
            if key not in self.clients:
                if rc.spec.kind == "service":
                    self.clients[key] = node.create_client(rc.cls, rc.spec.name, callback_group=self.group)
                else:
                    self.clients[key] = ActionClient(node, rc.cls, rc.spec.name, callback_group=self.group)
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
                    self.bad[i] = f"{features[i].field_text} unreadable in the last message ({type(e).__name__}: {e})"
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
            out = [s for s in out if not s.startswith(f"feature {name!r}")] + [f"feature {name!r}: {why}"]
        return out

    def state(self) -> int:
        return self.board.bits()

    # ------------------------------------------------------------ waiting
    def _future(self) -> Future:
        fut = Future(executor=self.node.executor)
        fut.add_done_callback(lambda _f: None)  # makes set_result wake the executor
        return fut

    async def until(self, pred: Callable[[], bool], timeout: float, poll: float = 0.0) -> bool:
        """Wait until ``pred()`` holds after a feature message (or every ``poll`` s), or ``timeout`` seconds."""
        if pred():
            return True
        if timeout <= 0:
            return False
        fut = self._future()
        entry = (pred, fut)
        self.waiters.append(entry)
        timers = [self.node.create_timer(timeout, lambda: fut.done() or fut.set_result(False),
                                         callback_group=self.group)]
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
        timer = self.node.create_timer(max(timeout, 1e-3), lambda: fut.done() or fut.set_result(False),
                                       callback_group=self.group)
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
        """Call the robot once: (True: done, False: the robot says it failed, None: no answer in time), and why."""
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
            return None, f"action {spec.name} did not accept or reject the goal within {spec.timeout:g} s"
        handle = gfut.result()
        if handle is None or not handle.accepted:
            return False, f"action {spec.name} rejected the goal"
        rfut = handle.get_result_async()
        if not await self._within(rfut, t_end - self.clock()):
            handle.cancel_goal_async()
            return None, f"action {spec.name} did not finish within {spec.timeout:g} s (goal cancelled)"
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

    async def readback(self, since: float, settle: float, effect: Callable[[int], bool] | None) -> tuple[int, str]:
        """The state after a call that ended at ``since``: every feature newer than ``since`` and ``effect`` holding,
        or ``settle`` seconds passed (then the fresh state as it is). '' or why it is unknown."""
        board = self.board

        def done() -> bool:
            return board.fresh_since(since) and (effect is None or effect(board.bits()))

        await self.until(done, settle)
        if not board.fresh_since(since):
            limit = max(f.stale_after for f in self.spec.features)
            if not await self.until(lambda: board.fresh_since(since), limit):
                old = [f.name for f, t in zip(self.spec.features, board.stamps) if t is None or t < since]
                return board.bits(), f"no fresh reading of {', '.join(old)} after the call (within {limit:g} s)"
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
            return Outcome(R.REFUSED, f"{a.name} refused: the state is unknown: {'; '.join(stale)}", False, before,
                           before)
        why = guard_reason(a, before, self.spec.feature_names)
        if why:
            return Outcome(R.REFUSED, f"{a.name} refused: {why}", False, before, before)
        t_end = t0 + a.call.timeout
        if not await self.until(lambda: self.ready(a.call), a.call.timeout, poll=0.05):
            return Outcome(R.WORLD_ERROR, f"{a.name} not sent: the robot's {a.call.kind} {a.call.name} is not "
                                          f"available (waited {a.call.timeout:g} s)", False, before, before)
        ok, why = await self.call(rc, t_end)
        since = self.clock()
        after, unknown = await self.readback(since, a.call.settle, a.effect_holds if ok else None)
        seconds = self.clock() - t0
        if ok is None:
            return Outcome(R.WORLD_ERROR, f"{a.name}: {why}", True, before, after, seconds)
        if unknown:
            return Outcome(R.WORLD_ERROR, f"{a.name}: {unknown}", True, before, after, seconds)
        if ok is False:
            return Outcome(R.OK, f"{a.name}: the robot reports failure: {why}", True, before, after, seconds)
        msg = "" if a.effect_holds(after) else f"{a.name}: the known effect did not show within {a.call.settle:g} s"
        return Outcome(R.OK, msg, True, before, after, seconds)

    async def reset(self) -> Outcome:
        """Bring the robot to its start state (the reset call, or the reset actions in order)."""
        R = self.R
        t0 = self.clock()
        before = self.state()
        spec = self.spec.reset
        if spec.none:
            return Outcome(R.CONFIG, f"robot {self.spec.name!r} declares no reset ({self.spec.source}): "
                                     "training runs without resets", False, before, before)
        if spec.call is not None:
            rc = self.robot.reset
            if not await self.until(lambda: self.ready(spec.call), spec.call.timeout, poll=0.05):
                return Outcome(R.WORLD_ERROR, f"reset not sent: the robot's {spec.call.kind} {spec.call.name} is "
                                              f"not available (waited {spec.call.timeout:g} s)", False, before, before)
            ok, why = await self.call(rc, t0 + spec.call.timeout)
            after, unknown = await self.readback(self.clock(), spec.call.settle, None)
            if ok is not True or unknown:
                return Outcome(R.WORLD_ERROR, f"reset failed: {why or unknown}", True, before, after,
                               self.clock() - t0)
            return Outcome(R.OK, "", True, before, after, self.clock() - t0)
        after = before
        for i in spec.actions:
            out = await self.act(i)
            if out.code != R.OK:
                return Outcome(out.code, f"reset: {out.message}", out.executed, before, out.after,
                               self.clock() - t0)
            after = out.after
        return Outcome(R.OK, "", True, before, after, self.clock() - t0)

    def destroy(self) -> None:
        for c in self.clients.values():
            c.destroy()
        for s in self.subscriptions:
            self.node.destroy_subscription(s)
