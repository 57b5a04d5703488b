"""skill_server: the MEP learner behind ROS 2 services.

Services (std_srvs/Trigger, JSON replies): ``skills/<skill>/execute`` (SkillResult),
``skills/<skill>/propose`` (Proposal), ``skill_server/train`` (TrainReport),
``skill_server/list`` (SkillList), ``skill_server/save|load|cancel`` (Reply). Topics:
``skill_server/events`` (SkillEvent), ``skill_server/library`` (LibrarySnapshot, latched),
``skill_server/feedback`` (Feedback). Subscribes ``world/transitions`` and learns from every
transition it did not cause itself (told apart by ``(session, seq)``, duplicates dropped).

Concurrency (tested on 2 cores): a SingleThreadedExecutor; long requests (execute, train, load,
save, propose) are ``async`` callbacks in a Reentrant group that take the agent lock *without
blocking* and await the work on one worker thread (:class:`~mep_ros.nodes._common.Offload`): a
second request is refused at once with ``success=False`` "busy", while list/cancel and the
transition subscription keep being served. The port to the world calls ``world/act/<action>``
through a private node + executor driven by ``spin_once`` (:class:`mep_ros.client.ServiceCaller`),
never ``spin_until_future_complete``; nested skills run in-process, so there is no nested
ROS call and no deadlock. Every wait has a timeout.
"""

from __future__ import annotations

import collections
import json
import os
import threading
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from mep_msgs_py import names
from mep_msgs_py.messages import (Feedback, LibrarySnapshot, Proposal, Reply, SkillEvent, SkillList,
                                  SkillResult, State, TrainReport, Transition, WorldDescription, decode, encode)
from mep_msgs_py.qos import EVENTS, LATCHED, LOSSLESS
from mep_ros.client import SERVICE_QOS, ServiceCaller
from mep_ros.core.errors import CommunicationError, MepError, MessageError
from mep_ros.core.learner import MepAgent, MepConfig, load_library, save_library
from mep_ros.core.learner.planner import PAPER_CONFIG, PLUS_CONFIG

#: learner variants selectable by the ``variant`` parameter
VARIANTS = {"mep_plus": PLUS_CONFIG, "mep": PAPER_CONFIG}
from mep_ros.core.port import WorldInterface

from ._common import (ALLOWED_DIRS_DOC, Offload, RateLimitedLog, allowed_dirs, confine, declare, fail, introspect,
                      reply, run)
from .world_sim import interface_from_description

NODE_NAME = "skill_server"


class RosWorldPort:
    """A :class:`~mep_ros.core.port.WorldPort` over world_sim's services.

    ``act`` calls ``world/act/<action>`` and returns the state in the reply's Transition;
    ``observe`` returns the state of the last reply (the caller refreshes it with ``world/observe``
    before each request, see :meth:`refresh`); ``reset`` calls ``world/reset``. ``own`` collects the
    ``(session, seq)`` of every transition this port caused.
    """

    def __init__(self, caller: ServiceCaller, interface: WorldInterface, state: int, session: str,
                 act_timeout: float = 5.0) -> None:
        self.caller = caller
        self.interface = interface
        self.session = session
        self.act_timeout = act_timeout
        self.services = [names.world_act(a) for a in interface.actions]
        self.state = int(state)
        self.key = (0, 0)
        self.own: set[tuple[str, int]] = set()
        self.steps = 0

    def refresh(self) -> int:
        """Fetch the world's current state (``world/observe``): others may have moved it."""
        res = self.caller.call(names.WORLD_OBSERVE, timeout=self.act_timeout, discovery_timeout=self.act_timeout)
        s = decode(res.message, State)
        if s.session != self.session:
            self._adopt(s.session)
        self.state, self.key = s.state, (s.episode, s.seq)
        return s.state

    def _adopt(self, session: str) -> None:
        """world_sim restarted (a new session): continue with it if it is the same world, else refuse."""
        from mep_ros.core.learner.library import world_signature

        res = self.caller.call(names.WORLD_DESCRIBE, timeout=self.act_timeout, discovery_timeout=self.act_timeout)
        iface = interface_from_description(decode(res.message, WorldDescription))
        if world_signature(iface) != world_signature(self.interface):
            raise CommunicationError(f"the world restarted as a different world ({iface.name!r}, session {session}; "
                                     f"this library is for {self.interface.name!r}): restart the skill server")
        self.session = session
        self.own.clear()
        self.key = (0, 0)

    def observe(self) -> int:
        return self.state

    def act(self, action: int) -> int:
        res = self.caller.call(self.services[action], timeout=self.act_timeout, discovery_timeout=self.act_timeout)
        if not res.success:
            raise CommunicationError(f"world refused {self.interface.actions[action]}: {res.message[:200]}")
        t = decode(res.message, Transition)
        self.own.add((t.session, t.seq))
        self.steps += 1
        key = (t.episode, t.seq)
        if key >= self.key:
            self.state, self.key = t.after, key
        return t.after

    def reset(self) -> int:
        res = self.caller.call(names.WORLD_RESET, timeout=self.act_timeout)
        s = decode(res.message, State)
        self.state, self.key = s.state, (s.episode, s.seq)
        return s.state


def _jsonable(d: Any) -> Any:
    return json.loads(json.dumps(d, default=str))


class SkillServer(Node):
    """The skill server node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        variant = str(declare(self, "variant", "mep_plus", "learner variant giving the defaults of the settings "
                                                          "below: 'mep_plus' (ours, default) or 'mep' (the paper's)"))
        if variant not in VARIANTS:
            raise MepError(f"parameter variant: unknown learner variant {variant!r}; expected one of {', '.join(VARIANTS)}")
        defaults = VARIANTS[variant].to_dict()
        cfg: dict[str, Any] = {}
        for k, v in defaults.items():
            cfg[k] = declare(self, k, v, f"learner setting MepConfig.{k} (see docs/learner.md)")
        self.config = MepConfig.from_dict(cfg)
        self.seed = int(declare(self, "seed", 0, "seed of the learner's random generator"))
        self.library_path = str(declare(self, "library_path", "", "skill library file: loaded at start when "
                                                                     "present, saved on request, periodically and on shutdown ('' = none)"))
        allowed = allowed_dirs(declare(self, "allowed_dirs", "", ALLOWED_DIRS_DOC))
        if self.library_path:  # save/load never write or read outside the configured directories
            self.library_path = str(confine(self.library_path, allowed, "library_path"))
        self.autosave_period = float(declare(self, "autosave_period", 30.0, "save the library every N seconds "
                                                                             "while it changes (0 = off)"))
        self.autosave_observations = int(declare(self, "autosave_observations", 1000, "save after M new "
                                                                                      "transitions (0 = off)"))
        self.execute_budget = int(declare(self, "execute_budget", 0, "primitive step budget of one skill "
                                                                      "execution (0 = the world's episode length)"))
        self.greedy = bool(declare(self, "greedy", self.config.greedy_eval, "execute skills greedily (no "
                                                                             "exploration) when called as services"))
        self.act_timeout = float(declare(self, "act_timeout", 5.0, "timeout of one world/act call (s)"))
        self.world_timeout = float(declare(self, "world_timeout", 0.0, "give up waiting for world/describe "
                                                                         "after this many seconds (0 = keep trying)"))
        self.introspection = bool(declare(self, "introspection", True, "publish service events for the recorder"))
        ev = str(declare(self, "events", "all", "SkillEvents to publish: 'all' or a comma list of arm_created, "
                                                "arm_refined, arm_retired, arm_selected, skill_executed ('none' = off)"))
        tev = str(declare(self, "train_events", "arm_created,arm_refined,arm_retired",
                          "SkillEvents to publish during skill_server/train (same syntax; the selections and "
                          "executions of training are ~4 per step and cost ~0.2 ms each to publish)"))
        self.exec_filter = self._filter(ev)
        self.train_filter = self._filter(tev)
        self.event_filter = self.exec_filter

        self.group = ReentrantCallbackGroup()
        self.connect_group = MutuallyExclusiveCallbackGroup()
        self.lock = threading.Lock()  # the request lock: taken (non-blocking) by the one running request
        self.work_lock = threading.Lock()  # held by the worker thread while it uses the agent
        self.cancel_event = threading.Event()
        self.running = ""
        self.agent: MepAgent | None = None
        self.port: RosWorldPort | None = None
        self.interface: WorldInterface | None = None
        self.session = ""
        self.skill_services: dict[str, tuple[Any, Any]] = {}
        self.skill_list: list[str] = []
        self.foreign: collections.deque[Transition] = collections.deque(maxlen=200_000)
        self.last_seq: dict[str, int] = {}
        self.observations = 0
        self.unsaved = 0
        self.last_save = time.monotonic()
        self.dirty = False
        self.log_bad = RateLimitedLog(self)
        self.started = time.monotonic()
        self.last_library = 0.0
        self.library_due = False
        self.library_period = float(declare(self, "library_period", 2.0, "publish skill_server/library at "
                                                                          "most this often (s)"))

        self.pub_events = self.create_publisher(String, names.SKILL_SERVER_EVENTS, EVENTS)
        self.pub_library = self.create_publisher(String, names.SKILL_SERVER_LIBRARY, LATCHED)
        self.pub_feedback = self.create_publisher(String, names.SKILL_SERVER_FEEDBACK, EVENTS)
        # The transitions subscription lives on the port's private node (below): it is served by
        # the worker thread's spin_once loop while a request runs and by the housekeeping timer
        # when idle, so the ~5,000 own transitions of a training run cost no main-thread wake-ups
        # and no GIL hand-offs (measured: 6.8 s -> see docs/ros.md for 2,000 steps).
        for name, cb in ((names.SKILL_SERVER_TRAIN, self._on_train), (names.SKILL_SERVER_LIST, self._on_list),
                         (names.SKILL_SERVER_SAVE, self._on_save), (names.SKILL_SERVER_LOAD, self._on_load),
                         (names.SKILL_SERVER_CANCEL, self._on_cancel)):
            self._service(name, cb)
        self.caller = ServiceCaller(parent=self, name="skill_server_port")
        self.sub_transitions = self.caller.node.create_subscription(String, names.WORLD_TRANSITIONS,
                                                                    self._on_transition, LOSSLESS)
        self.offload = Offload(self, "skill_server_worker")
        self.create_timer(0.25, self._housekeeping, callback_group=self.connect_group)
        self.get_logger().info(f"waiting for the world (world/describe), pid {os.getpid()}")

    @staticmethod
    def _filter(text: str) -> set[str]:
        text = text.strip()
        if text == "all":
            return set()
        if text == "none":
            return {"__none__"}
        return {e.strip() for e in text.split(",") if e.strip()}

    def _service(self, name: str, cb: Any) -> Any:
        srv = self.create_service(Trigger, name, cb, qos_profile=SERVICE_QOS, callback_group=self.group)
        introspect(self, srv, self.introspection)
        return srv

    # ----------------------------------------------------------------------- world connection
    def _connect(self) -> None:
        ok, msg = self.caller.call_json(names.WORLD_DESCRIBE, WorldDescription, timeout=5.0, discovery_timeout=0.2)
        if not ok or not isinstance(msg, WorldDescription):
            raise CommunicationError(f"world/describe failed: {getattr(msg, 'message', msg)}")
        iface = interface_from_description(msg)
        agent = None
        if self.library_path and Path(self.library_path).exists():
            agent = load_library(self.library_path, iface)  # LibraryError -> refuse to start with a clear error
            self.get_logger().info(f"loaded library {self.library_path}: {len(agent.skill_names())} skills")
        if agent is None:
            agent = MepAgent(iface, self.config, seed=self.seed)
        self.interface = iface
        self.session = msg.session
        self.port = RosWorldPort(self.caller, iface, msg.state, msg.session, self.act_timeout)
        self._install(agent)
        self.get_logger().info(f"world {iface.name!r} ({iface.n_features} features, {iface.n_actions} actions): "
                               f"{len(self.skill_list)} skills")

    def _install(self, agent: MepAgent) -> None:
        agent.add_listener(self._on_event)
        self.agent = agent
        self.skill_list = list(agent.skill_names())
        self._publish_library(force=True)

    def _housekeeping(self) -> None:
        """Timer: connect to the world, add services of new skills, drain observations, autosave."""
        if self.agent is None:
            try:
                self._connect()
            except CommunicationError:
                if self.world_timeout and time.monotonic() - self.started > self.world_timeout:
                    raise
                return
        for skill in list(self.skill_list):
            if skill not in self.skill_services:
                self._add_skill_services(skill)
        if self.lock.acquire(blocking=False):
            try:
                self._take_transitions(2000)  # bounded: ~0.1 s of the main thread per tick, 8k/s
                n0 = self.observations
                self._drain()
                if self.observations != n0:  # learned from others: the latched snapshot is stale
                    self.library_due = True
                if self.library_due:
                    self._publish_library()
                self._maybe_autosave()
            finally:
                self.lock.release()

    def _add_skill_services(self, skill: str) -> None:
        async def on_execute(req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
            return await self._on_execute(skill, res)

        async def on_propose(req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
            return await self._on_propose(skill, res)

        ex = self._service(names.skill_execute(skill), on_execute)
        pr = self._service(names.skill_propose(skill), on_propose)
        self.skill_services[skill] = (ex, pr)

    # ----------------------------------------------------------------------- learning from others
    def _on_transition(self, msg: String) -> None:
        try:
            t = decode(msg.data, Transition)
        except MessageError as e:
            self.log_bad.warn(f"dropped a malformed message on world/transitions: {e}")
            return
        self.foreign.append(t)

    def _take_transitions(self, limit: int) -> int:
        """Take up to ``limit`` queued ``world/transitions`` messages straight from the subscription.

        The caller holds the request lock (no executor is spinning the port's node meanwhile).
        Before, an idle server drained them with ``spin_once(timeout_sec=0)`` until one brought
        nothing; that stopped after about one message per housekeeping tick, so an idle server
        learned ~4 foreign transitions per second (the load bench: 280 of 5,000 after 20 s) and
        the backlog was served one message per ``spin_once`` inside later requests.
        """
        sub, n = self.sub_transitions, 0
        with sub.handle:
            while n < limit:
                taken = sub.handle.take_message(String, False)
                if taken is None:
                    break
                self._on_transition(taken[0])
                n += 1
        return n

    def _drain(self) -> None:
        """Feed queued foreign transitions to the agent (caller holds the lock)."""
        agent, port = self.agent, self.port
        if agent is None or port is None:
            return
        while self.foreign:
            t = self.foreign.popleft()
            key = (t.session, t.seq)
            if t.seq <= self.last_seq.get(t.session, 0):
                continue  # duplicate or replayed out of order
            self.last_seq[t.session] = t.seq
            if key in port.own:
                port.own.discard(key)
                continue
            if not 0 <= t.action_index < agent.n_actions or agent.interface.actions[t.action_index] != t.action:
                self.log_bad.warn(f"dropped transition seq {t.seq}: action {t.action!r} is not in this world")
                continue
            try:
                agent.observe(t.before, t.action_index, t.after)
            except MepError as e:
                self.log_bad.warn(f"dropped transition seq {t.seq}: {e}")
                continue
            self.observations += 1
            self.unsaved += 1
            self.dirty = True
        if len(port.own) > 100_000:  # replies whose topic copy never came: forget the oldest
            for key in sorted(port.own, key=lambda k: k[1])[:50_000]:
                port.own.discard(key)
        self.skill_list = list(agent.skill_names())

    # ----------------------------------------------------------------------- events & snapshots
    def _on_event(self, ev: dict[str, Any]) -> None:
        kind = str(ev.get("event", ""))
        if self.event_filter and kind not in self.event_filter:
            return
        try:
            data = {k: v for k, v in ev.items() if k not in ("event", "skill", "arm")}
            # built directly (one json.dumps): this runs for every decision of the learner
            text = json.dumps({"type": SkillEvent.TYPE, "version": SkillEvent.VERSION, "event": kind,
                               "skill": str(ev.get("skill", "")), "arm": [str(x) for x in ev.get("arm", ())],
                               "data": data, "stamp": time.time()}, separators=(",", ":"), default=str)
            self.pub_events.publish(String(data=text))
        except Exception as e:  # noqa: BLE001 - an event must never break learning
            self.log_bad.warn(f"event not published: {e}")
        if ev.get("event") == "arm_created":
            self.dirty = True

    def _publish_library(self, force: bool = False) -> None:
        """Publish the (latched) snapshot; at most once per ``library_period`` unless forced.

        The snapshot of a trained library is large (every arm), so after a skill call it is only
        marked due, and the housekeeping timer publishes it when the agent is free.
        """
        if self.agent is None:
            return
        if not force and time.monotonic() - self.last_library < self.library_period:
            self.library_due = True
            return
        self.library_due = False
        self.last_library = time.monotonic()
        snap = self.agent.snapshot()
        msg = LibrarySnapshot(world=str(snap.get("world", "")), skills=_jsonable(snap.get("skills", [])),
                              totals=_jsonable(snap.get("totals", {})), observations=self.observations,
                              stamp=time.time())
        self.pub_library.publish(String(data=encode(msg)))

    def _feedback(self, kind: str, done: int, total: int, message: str = "") -> None:
        self.pub_feedback.publish(String(data=encode(Feedback(source=NODE_NAME, kind=kind, done=done, total=total,
                                                              message=message, stamp=time.time()))))

    # ----------------------------------------------------------------------- persistence
    def _save(self) -> Path | None:
        if not self.library_path or self.agent is None:
            return None
        path = save_library(self.agent, self.library_path)
        self.unsaved = 0
        self.dirty = False
        self.last_save = time.monotonic()
        return path

    def _maybe_autosave(self) -> None:
        if not self.library_path or self.agent is None:
            return
        due_obs = self.autosave_observations and self.unsaved >= self.autosave_observations
        due_time = self.autosave_period and self.dirty and time.monotonic() - self.last_save >= self.autosave_period
        if due_obs or due_time:
            try:
                self._save()
            except (OSError, MepError) as e:
                self.log_bad.warn(f"autosave to {self.library_path} failed: {e}")

    def on_shutdown(self) -> None:
        """Stop a running request, then save the library (called by main)."""
        self.cancel_event.set()
        if self.work_lock.acquire(timeout=10.0):
            try:
                self._drain()
                if self._save():
                    print(f"skill_server: saved library {self.library_path}", flush=True)
            except (OSError, MepError) as e:
                print(f"skill_server: could not save library: {e}", flush=True)
            finally:
                self.work_lock.release()
        else:
            print("skill_server: a request did not stop within 10 s; library not saved", flush=True)
        self.offload.shutdown()

    # ----------------------------------------------------------------------- guarded requests
    async def _guarded(self, response: Trigger.Response, what: str, work: Callable[[], Any]) -> Trigger.Response:
        """Run ``work`` on the worker thread under the agent lock, or refuse at once.

        No world yet / busy / an error -> ``success=False`` with a Reply naming the problem.
        """
        if self.agent is None or self.port is None:
            return fail(response, "no world yet: waiting for world/describe", "no_world")
        if not self.lock.acquire(blocking=False):
            return fail(response, f"busy: {self.running or 'another request'} is running", "busy",
                        running=self.running)
        self.running = what
        self.cancel_event.clear()
        try:
            return await self.offload.run(lambda: self._locked(response, what, work))
        finally:
            self.running = ""
            self.lock.release()

    def _locked(self, response: Trigger.Response, what: str, work: Callable[[], Any]) -> Trigger.Response:
        with self.work_lock:
            return self._locked_inner(response, what, work)

    def _locked_inner(self, response: Trigger.Response, what: str, work: Callable[[], Any]) -> Trigger.Response:
        try:
            self._take_transitions(20000)
            self._drain()
            return work()
        except CommunicationError as e:
            return fail(response, f"{what}: the world did not answer: {e}", "world")
        except MepError as e:
            return fail(response, f"{what}: {e}", type(e).__name__)
        except Exception as e:  # noqa: BLE001 - a bug: answer, log, keep serving
            self.get_logger().error(f"{what}: internal error {type(e).__name__}: {e}")
            return fail(response, f"{what}: internal error {type(e).__name__}: {e}", "internal")
        finally:
            try:
                self._drain()
                self._publish_library()
                self._maybe_autosave()
            except Exception as e:  # noqa: BLE001
                self.log_bad.warn(f"after {what}: {e}")

    def _budget(self) -> int:
        assert self.interface is not None
        return self.execute_budget or self.interface.episode_length or 100

    async def _on_execute(self, skill: str, response: Trigger.Response) -> Trigger.Response:
        def work() -> Trigger.Response:
            assert self.agent is not None and self.port is not None
            t0 = time.perf_counter()
            self.port.refresh()
            self._feedback("execute", 0, self._budget(), skill)
            r = self.agent.execute(skill, self.port, self._budget(), cancel=self.cancel_event.is_set,
                                   greedy=self.greedy)
            res = SkillResult(skill=r.skill, success=bool(r.success), steps=int(r.steps),
                              start_state=int(r.start_state), end_state=int(r.end_state),
                              arm=tuple(str(x) for x in r.arm), message=str(r.message),
                              cancelled=bool(r.cancelled), seconds=time.perf_counter() - t0)
            self.dirty = True
            self.unsaved += res.steps
            self._feedback("execute", res.steps, self._budget(), f"{skill}: {res.message}")
            return reply(response, res, res.success)
        return await self._guarded(response, f"execute {skill}", work)

    async def _on_propose(self, skill: str, response: Trigger.Response) -> Trigger.Response:
        def work() -> Trigger.Response:
            assert self.agent is not None and self.port is not None
            state = self.port.refresh()
            return reply(response, Proposal(skill=skill, state=state,
                                            data=_jsonable(self.agent.propose(skill, state))), True)
        return await self._guarded(response, f"propose {skill}", work)

    async def _on_train(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        steps = int(self.get_parameter("train_steps").value)

        def progress(done: int, total: int) -> None:
            self._feedback("train", done, total)
            self._publish_library()
            self._maybe_autosave_training(done)

        def work() -> Trigger.Response:
            assert self.agent is not None and self.port is not None
            start = self.agent.total_steps if hasattr(self.agent, "total_steps") else 0
            self._last_train_save = 0
            self.port.refresh()
            self.event_filter = self.train_filter
            try:
                r = self.agent.train(self.port, steps, progress=progress, cancel=self.cancel_event.is_set)
            finally:
                self.event_filter = self.exec_filter
            self._publish_library(force=True)
            self.dirty = True
            self.unsaved += int(r.get("steps", 0))
            rep = TrainReport(steps=int(r.get("steps", 0)), seconds=float(r.get("seconds", 0.0)),
                              skills=tuple(self.agent.skill_names()), arms=int(r.get("arms", 0)),
                              cancelled=bool(r.get("cancelled", False)),
                              data=_jsonable({k: v for k, v in r.items() if k not in ("steps", "seconds", "arms")}
                                             | {"start_steps": start}))
            return reply(response, rep, not rep.cancelled)
        return await self._guarded(response, "train", work)

    def _maybe_autosave_training(self, done: int) -> None:
        """Autosave during a long training run (same thread as the agent: safe)."""
        if not self.library_path:
            return
        new = done - getattr(self, "_last_train_save", 0)
        due_obs = self.autosave_observations and new >= self.autosave_observations
        due_time = self.autosave_period and time.monotonic() - self.last_save >= self.autosave_period
        if due_obs or due_time:
            try:
                self._save()
                self._last_train_save = done
            except (OSError, MepError) as e:
                self.log_bad.warn(f"autosave failed: {e}")

    def _on_list(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        world = self.interface.name if self.interface else ""
        return reply(response, SkillList(skills=tuple(self.skill_list), busy=bool(self.running), world=world), True)

    async def _on_save(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.library_path:
            return fail(response, "save: parameter library_path is not set", "config")

        def work() -> Trigger.Response:
            path = self._save()
            return reply(response, Reply(ok=True, message=f"saved {path}", data={"path": str(path)}), True)
        return await self._guarded(response, "save", work)

    async def _on_load(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.library_path:
            return fail(response, "load: parameter library_path is not set", "config")

        def work() -> Trigger.Response:
            assert self.interface is not None
            agent = load_library(self.library_path, self.interface)
            self._install(agent)
            return reply(response, Reply(ok=True, message=f"loaded {self.library_path}",
                                         data={"skills": len(self.skill_list)}), True)
        return await self._guarded(response, "load", work)

    def _on_cancel(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        running = self.running
        if not running:
            return reply(response, Reply(ok=True, message="nothing to cancel"), True)
        self.cancel_event.set()
        return reply(response, Reply(ok=True, message=f"cancelling {running}", data={"running": running}), True)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros skill_server``, ``python -m mep_ros.nodes.skill_server``)."""
    return run(NODE_NAME, SkillServer, args)


if __name__ == "__main__":
    raise SystemExit(main())
