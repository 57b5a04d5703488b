"""skill_server: the MEP learner behind typed ROS 2 services and actions.

Services: ``skill_server/execute`` (Execute: skill, budget, mode), ``skill_server/propose``
(Propose), ``skill_server/train`` (Train: steps), ``skill_server/list`` (ListSkills),
``skill_server/save|load`` (SaveLibrary/LoadLibrary: path), ``skill_server/cancel`` (Cancel),
``skill_server/export_pddl`` (ExportPddl: the learned model as PDDL text).
Actions: ``skill_server/execute_skill`` (ExecuteSkill: step feedback at most every ``feedback_period``,
the last step's always; cancel at the next step boundary) and ``skill_server/train_skills`` (Train: progress, cancel). Topics:
``skill_server/events`` (SkillEvent), ``skill_server/library`` (LibrarySnapshot, latched),
``skill_server/feedback`` (Feedback), ``skill_server/result`` (SkillResult of every execution).
It learns every step of its world (and of its ``peers``) it did not cause, as the world recorded it
(``world/history``; the topic ``world/transitions`` only says that a step happened; see :mod:`mep_ros.ros.intake`).

The node wires ROS to the learner and holds no algorithm: the port to the world is
:mod:`mep_ros.ros.world_port`, one-request-at-a-time is :mod:`mep_ros.ros.guard`, when to save is
:mod:`mep_ros.ros.autosave`, message conversion is :mod:`mep_ros.ros.convert`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from rclpy.action import CancelResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node

from mep_msgs.action import ExecuteSkill
from mep_msgs.action import Train as TrainAction
from mep_msgs.msg import Feedback, LibrarySnapshot, Reply, SkillEvent, SkillList, SkillResult, TrainReport, Transition
from mep_msgs.srv import Cancel, Execute, ExportPddl, History, ListSkills, LoadLibrary, Propose, SaveLibrary, Train
from mep_msgs_py import names
from mep_msgs_py.qos import EVENTS, LATCHED, LOSSLESS_LIVE
from mep_msgs_py.values import MAX_TEXT, bits_to_values, reply, stamp
from mep_ros.client import SERVICE_QOS, ServiceCaller
from mep_ros.core.errors import CommunicationError, MepError, UnknownNameError
from mep_ros.core.learner import VARIANTS, MepAgent, MepConfig, load_library, save_library
from mep_ros.core.port import WorldInterface
from mep_ros.core.safe_files import lstat_at
from mep_ros.core.stacks.export import pddl_texts
from mep_ros.core.stacks.pddl import learned_model
from mep_ros.ros.autosave import AutosavePolicy
from mep_ros.ros.convert import event_msg, proposal_msg, refused_skill, skill_result_msg, snapshot_msg, train_report_msg
from mep_ros.ros.feedback import FeedbackThrottle
from mep_ros.ros.guard import RequestGuard
from mep_ros.ros.intake import TransitionIntake
from mep_ros.ros.params import RESULT_TIMEOUT, Param, current, declare
from mep_ros.ros.paths import ALLOWED_DIRS_DOC, allowed_dirs, confine, open_place
from mep_ros.ros.runtime import RateLimitedLog, action_server, introspect, run
from mep_ros.ros.world_port import RosWorldPort, describe

NODE_NAME = "skill_server"
EVENT_KINDS = ("arm_created", "arm_refined", "arm_retired", "arm_selected", "skill_executed")

#: execute_skill feedback rate (read at each execution)
FEEDBACK_PERIOD = Param("feedback_period", 0.05, "send an execute_skill feedback at most every N seconds (0 = after "
                        "every step); the last step's is always sent", min=0.0, max=3600.0, dynamic=True)

PARAMS = (
    Param("variant", "mep_plus", "learner variant giving the defaults of the learner settings",
          choices=tuple(VARIANTS)),
    Param("seed", 0, "seed of the learner's random generator", min=0, max=2 ** 31 - 1),
    Param("library_path", "", "skill library file: loaded at start when present, saved on request, periodically "
                              "and on shutdown ('' = none)"),
    Param("allowed_dirs", "", ALLOWED_DIRS_DOC),
    Param("autosave_period", 30.0, "save the library every N seconds while it changes (0 = off)", min=0.0, max=1e6),
    Param("autosave_observations", 1000, "save after M new steps or transitions (0 = off)", min=0, max=10 ** 9),
    Param("execute_budget", 0, "default primitive step budget of one skill execution (0 = the world's episode length)",
          min=0, max=10 ** 6),
    Param("greedy", True, "execute skills greedily (no exploration) when a request says DEFAULT"),
    Param("act_timeout", 5.0, "timeout of one world/act call (s)", min=0.01, max=3600.0),
    Param("outage_timeout", 60.0, "a training whose step failed (the world did not answer) waits this long for the "
                                  "world to answer again, then resumes (0 = fail at once)", min=0.0, max=1e6),
    Param("world_timeout", 0.0, "give up waiting for world/describe after this many seconds (0 = keep trying)",
          min=0.0, max=1e6),
    Param("introspection", True, "publish service events for the recorder"),
    Param("events", "all", "SkillEvents to publish: 'all', 'none' or a comma list of " + ", ".join(EVENT_KINDS)),
    Param("train_events", "arm_created,arm_refined,arm_retired", "SkillEvents to publish during training (same "
          "syntax; the selections and executions of training are ~4 per step)"),
    Param("library_period", 2.0, "publish skill_server/library at most this often (s)", min=0.0, max=3600.0),
    Param("peers", "", "comma list of other robots' namespaces (e.g. /robot2,/robot3) whose world steps "
                       "this server also learns (from their world/history; '' = none: only its own world teaches)"),
    RESULT_TIMEOUT,
    FEEDBACK_PERIOD,
)
#: the learner settings that may change while the node runs (read at each use)
TRAIN_STEPS = Param("train_steps", 5000, "primitive steps of a train request that asks for 0", min=1, max=10 ** 7,
                    dynamic=True)


def _event_filter(text: str, param: str) -> set[str] | None:
    """None = all events; else the set to publish."""
    text = text.strip()
    if text == "all":
        return None
    if text == "none":
        return set()
    kinds = {e.strip() for e in text.split(",") if e.strip()}
    bad = sorted(kinds - set(EVENT_KINDS))
    if bad:
        raise MepError(f"parameter {param}: unknown event {bad[0]!r}; expected 'all', 'none' or a comma list of "
                       f"{', '.join(EVENT_KINDS)}")
    return kinds


def _learner_params(variant: str) -> list[Param]:
    """One parameter per MepConfig setting, with the variant's default (train_steps is dynamic)."""
    out = []
    for k, v in VARIANTS[variant].to_dict().items():
        if k == TRAIN_STEPS.name:
            out.append(Param(k, int(v), TRAIN_STEPS.description, TRAIN_STEPS.min, TRAIN_STEPS.max, dynamic=True))
        elif isinstance(v, (bool, int, float, str)):
            out.append(Param(k, v, f"learner setting MepConfig.{k} (see docs/learner.md)"))
    return out


class SkillServer(Node):
    """The skill server node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = declare(self, PARAMS)
        self.p = p
        learner = _learner_params(p["variant"])
        self.train_param = next(q for q in learner if q.name == TRAIN_STEPS.name)
        self.config = MepConfig.from_dict(declare(self, learner))  # ConfigError names the setting
        self.exec_filter = _event_filter(p["events"], "events")
        self.train_filter = _event_filter(p["train_events"], "train_events")
        self.event_filter = self.exec_filter
        self.allowed = allowed_dirs(p["allowed_dirs"])
        if p["library_path"]:
            confine(p["library_path"], self.allowed, "parameter library_path")

        self.group = ReentrantCallbackGroup()
        self.housekeeping_group = MutuallyExclusiveCallbackGroup()
        self.guard = RequestGuard(self, NODE_NAME)
        self.autosave = AutosavePolicy(p["autosave_period"], p["autosave_observations"])
        self.log_bad = RateLimitedLog(self)
        self.agent: MepAgent | None = None
        self.port: RosWorldPort | None = None
        self.interface: WorldInterface | None = None
        self.started = time.monotonic()
        self.last_library = 0.0
        self.library_due = False

        self.pub_events = self.create_publisher(SkillEvent, names.SKILL_SERVER_EVENTS, EVENTS)
        self.pub_library = self.create_publisher(LibrarySnapshot, names.SKILL_SERVER_LIBRARY, LATCHED)
        self.pub_feedback = self.create_publisher(Feedback, names.SKILL_SERVER_FEEDBACK, EVENTS)
        self.pub_result = self.create_publisher(SkillResult, names.SKILL_SERVER_RESULT, EVENTS)
        for srv_type, name, cb in ((Execute, names.SKILL_SERVER_EXECUTE, self._on_execute),
                                   (Propose, names.SKILL_SERVER_PROPOSE, self._on_propose),
                                   (Train, names.SKILL_SERVER_TRAIN, self._on_train),
                                   (ListSkills, names.SKILL_SERVER_LIST, self._on_list),
                                   (SaveLibrary, names.SKILL_SERVER_SAVE, self._on_save),
                                   (LoadLibrary, names.SKILL_SERVER_LOAD, self._on_load),
                                   (Cancel, names.SKILL_SERVER_CANCEL, self._on_cancel),
                                   (ExportPddl, names.SKILL_SERVER_EXPORT_PDDL, self._on_export_pddl)):
            srv = self.create_service(srv_type, name, cb, qos_profile=SERVICE_QOS, callback_group=self.group)
            introspect(self, srv, p["introspection"])
        self.execute_action = action_server(self, ExecuteSkill, names.SKILL_SERVER_EXECUTE_SKILL, self._on_execute_goal,
                                            self._on_cancel_goal, p["result_timeout"], callback_group=self.group,
                                            feedback_pub_qos_profile=EVENTS)
        self.train_action = action_server(self, TrainAction, names.SKILL_SERVER_TRAIN_SKILLS, self._on_train_goal,
                                          self._on_cancel_goal, p["result_timeout"], callback_group=self.group)
        # The port's private node carries the transitions subscription: it is drained by the worker
        # while a request runs and by the housekeeping timer when idle (no main-thread wake-ups).
        self.caller = ServiceCaller(parent=self, name="skill_server_port")
        # world/transitions of the own world and of each peer are hints; what is learned is fetched from
        # that world's world/history (mep_ros.ros.intake): nothing forged is learned, nothing dropped is lost.
        peers = [ns.strip().rstrip("/") for ns in p["peers"].split(",") if ns.strip()]
        self.intake = TransitionIntake(
            self.caller.node, Transition, self.log_bad,
            [("", names.WORLD_TRANSITIONS, LOSSLESS_LIVE, self._history(names.WORLD_HISTORY, p["act_timeout"]))]
            + [(ns, f"{ns}/{names.WORLD_TRANSITIONS}", LOSSLESS_LIVE,
                self._history(f"{ns}/{names.WORLD_HISTORY}", min(2.0, p["act_timeout"]))) for ns in peers])
        self.create_timer(0.25, self._housekeeping, callback_group=self.housekeeping_group)
        self.get_logger().info(f"waiting for the world (world/describe), pid {os.getpid()}")

    # ----------------------------------------------------------------------- world connection
    def _history(self, service: str, timeout: float) -> Callable[[int, int], Any]:
        """``fetch(from_seq, count)`` of a world's ``world/history`` (CommunicationError if it does not answer)."""
        def fetch(from_seq: int, count: int) -> Any:
            res = self.caller.call(History, service, History.Request(from_seq=from_seq, max_count=count),
                                   timeout=timeout, discovery_timeout=min(timeout, 0.5))
            if res.reply.code != Reply.OK:
                raise CommunicationError(f"{service}: {res.reply.message}")
            return res
        return fetch

    def _connect(self) -> None:
        iface, desc = describe(self.caller, timeout=5.0, discovery_timeout=0.2)
        agent = None
        path = self.p["library_path"]
        if path:
            with open_place(path, self.allowed, "parameter library_path", create=True) as place:
                if lstat_at(place.dir_fd, place.name) is not None:
                    agent = load_library(place, iface)
                    self.get_logger().info(f"loaded library {path}: {len(agent.skill_names())} skills")
        if agent is None:
            agent = MepAgent(iface, self.config, seed=self.p["seed"])
        self.interface = iface
        self.port = RosWorldPort(self.caller, iface, 0, desc.session, self.p["act_timeout"])
        self.port.refresh()
        self.intake.attach(iface, self.port)
        self._install(agent)
        self.get_logger().info(f"world {iface.name!r} ({iface.n_features} features, {iface.n_actions} actions): "
                               f"{len(agent.skill_names())} skills")

    def _install(self, agent: MepAgent) -> None:
        agent.add_listener(self._on_event)
        self.agent = agent
        self._publish_library(force=True)

    def _housekeeping(self) -> None:
        """Timer: connect to the world, learn queued transitions, publish the snapshot, autosave."""
        if self.agent is None:
            try:
                self._connect()
            except CommunicationError as e:
                waited = time.monotonic() - self.started
                if self.p["world_timeout"] and waited > self.p["world_timeout"]:
                    raise CommunicationError(f"no world answered world/describe within {waited:.1f} s "
                                             f"(parameter world_timeout = {self.p['world_timeout']} s): {e}") from e
            return
        if self.guard.lock.acquire(blocking=False):
            try:
                if self._learn_queued(2000):
                    self.library_due = True
                if self.library_due:
                    self._publish_library()
                self._maybe_autosave()
            finally:
                self.guard.lock.release()

    def _learn_queued(self, limit: int) -> int:
        """Learn from up to ``limit`` queued transitions of others (the caller holds the request lock)."""
        assert self.agent is not None
        n = self.intake.learn(self.agent, limit)
        if n:
            self.autosave.changed(n)
        return n

    # ----------------------------------------------------------------------- events & snapshots
    def _on_event(self, ev: dict[str, Any]) -> None:
        kind = str(ev.get("event", ""))
        if kind == "arm_created":
            self.autosave.changed(0)
        if self.event_filter is not None and kind not in self.event_filter:
            return
        try:
            self.pub_events.publish(event_msg(ev, self.interface.features if self.interface else ()))
        except Exception as e:  # noqa: BLE001 - an event must never break learning
            self.log_bad.warn(f"event not published: {e}")

    def _publish_library(self, force: bool = False) -> None:
        """Publish the (latched) snapshot; at most once per ``library_period`` unless forced."""
        if self.agent is None:
            return
        if not force and time.monotonic() - self.last_library < self.p["library_period"]:
            self.library_due = True
            return
        self.library_due = False
        self.last_library = time.monotonic()
        self.pub_library.publish(snapshot_msg(self.agent.snapshot(), self.intake.learned))

    def _feedback(self, kind: str, done: int, total: int, message: str = "") -> None:
        self.pub_feedback.publish(Feedback(stamp=stamp(), source=NODE_NAME, kind=kind, done=int(done),
                                           total=int(total), message=message[:1000]))

    # ----------------------------------------------------------------------- persistence
    def _save(self, path: str = "") -> Path | None:
        target = path or self.p["library_path"]
        if not target or self.agent is None:
            return None
        with open_place(target, self.allowed, "library path", create=True, not_in_recording=True) as place:
            written = save_library(self.agent, place)
        if not path or path == self.p["library_path"]:
            self.autosave.saved()
        return written

    def _maybe_autosave(self) -> None:
        if self.p["library_path"] and self.agent is not None and self.autosave.due():
            try:
                self._save()
            except (OSError, MepError) as e:
                self.autosave.saved()  # do not retry at every tick; the next change makes it due again
                self.log_bad.warn(f"autosave to {self.p['library_path']} failed: {e}")

    def on_shutdown(self) -> None:
        """Stop a running request, then save the library (called by main)."""
        if self.guard.shutdown(timeout=10.0):
            try:
                if self.agent is not None:
                    self._learn_queued(10 ** 6)
                if self._save():
                    print(f"skill_server: saved library {self.p['library_path']}", flush=True)
            except (OSError, MepError) as e:
                print(f"skill_server: could not save library: {e}", flush=True)
        else:
            print("skill_server: a request did not stop within 10 s; library not saved", flush=True)

    # ----------------------------------------------------------------------- requests
    async def _guarded(self, what: str, work: Callable[[], Any], refuse: Callable[[int, str], Any]) -> Any:
        if self.agent is None or self.port is None:
            return refuse(Reply.NO_WORLD, "no world yet: waiting for world/describe")
        return await self.guard.run(what, work, refuse, before=self._before, after=self._after)

    def _before(self) -> None:
        self._learn_queued(20000)

    def _after(self) -> None:
        self._learn_queued(20000)
        self._publish_library()
        self._maybe_autosave()

    def _budget(self, asked: int) -> int:
        assert self.interface is not None
        return int(asked) or self.p["execute_budget"] or self.interface.episode_length or 100

    def _greedy(self, mode: int) -> bool:
        if mode == Execute.Request.GREEDY:
            return True
        if mode == Execute.Request.EXPLORE:
            return False
        return bool(self.p["greedy"])

    def _check_request(self, skill: str, mode: int) -> None:
        if mode not in (Execute.Request.DEFAULT, Execute.Request.GREEDY, Execute.Request.EXPLORE):
            raise MepError(f"mode: got {mode}, expected 0 (DEFAULT), 1 (GREEDY) or 2 (EXPLORE)")
        assert self.agent is not None
        if skill not in self.agent.skill_names():
            raise UnknownNameError(f"no skill {skill[:MAX_TEXT]!r} (skill_server/list has the {len(self.agent.skill_names())}"
                                   f" skills)")

    def _run_skill(self, skill: str, budget: int, mode: int, on_feedback: Callable[[Any], None] | None,
                   cancel: Callable[[], bool]) -> Any:
        """Execute ``skill`` (worker thread); the typed SkillResult.

        A step the world does not answer (``act_timeout``: a cut link, a world that went away) ends
        the execution at once with ``WORLD_ERROR``, the reason, and the steps that did run (each
        learned once); it is not resumed as a training is: the caller asked for a behaviour from the
        state it saw, and decides what to do next (try again, re-plan). The failed step may still have
        run: its transition then comes back on ``world/transitions`` and is learned from there.
        """
        assert self.agent is not None and self.port is not None and self.interface is not None
        self._check_request(skill, mode)
        t0 = time.perf_counter()
        port = self.port
        start_state = port.refresh()
        budget = self._budget(budget)
        self._feedback("execute", 0, budget, skill)
        n = self.interface.n_features
        ran: dict[str, Any] = {"steps": 0, "arm": []}  # what ran so far (the result of an interrupted execution)
        throttle = FeedbackThrottle(current(self, FEEDBACK_PERIOD), on_feedback)

        def step(done: int, action: int, arm: Sequence[str], element: str, state: int) -> None:
            ran["steps"], ran["arm"] = done, list(arm)
            throttle.offer(lambda: ExecuteSkill.Feedback(steps_done=done, budget=budget,
                                                         action=port.interface.actions[action], element=element,
                                                         arm=list(arm), state=bits_to_values(state, n)))
        try:
            r = self.agent.execute(skill, port, budget, cancel=cancel, greedy=self._greedy(mode), on_step=step)
        except CommunicationError as e:
            r = None
            message = f"{skill}: step {ran['steps'] + 1} failed, execution stopped after {ran['steps']} steps: {e}"
            self.get_logger().warning(f"execution failed: {message}")
            res = SkillResult(reply=reply(Reply.WORLD_ERROR, message), skill=skill, success=False,
                              steps=int(ran["steps"]), budget=int(budget), arm=[str(x) for x in ran["arm"]],
                              seconds=time.perf_counter() - t0, start_state=bits_to_values(start_state, n),
                              end_state=bits_to_values(port.state, n))
        finally:
            throttle.flush()  # the last step's feedback always goes out, before the result
        if r is not None:
            res = skill_result_msg(r, self.interface, budget, time.perf_counter() - t0)
        self.autosave.changed(int(res.steps))
        self._feedback("execute", res.steps, budget, f"{skill}: {res.reply.message}")
        self.pub_result.publish(res)  # the bag holds every execution's result, also those run through the action
        return res

    async def _on_execute(self, request: Execute.Request, response: Execute.Response) -> Execute.Response:
        def work() -> Execute.Response:
            response.result = self._run_skill(request.skill, request.budget, request.mode, None,
                                              self.guard.cancel_event.is_set)
            return response

        def refuse(code: int, message: str) -> Execute.Response:
            response.result = refused_skill(request.skill, code, message, request.budget)
            return response
        return await self._guarded(f"execute {request.skill[:MAX_TEXT]}", work, refuse)

    # actions: every goal is accepted (a busy server answers the goal with a BUSY result, typed like any refusal)
    def _on_cancel_goal(self, goal_handle: Any) -> CancelResponse:
        return CancelResponse.ACCEPT

    async def _on_execute_goal(self, goal_handle: Any) -> ExecuteSkill.Result:
        goal = goal_handle.request
        result = ExecuteSkill.Result()
        guard = self.guard

        def cancel() -> bool:
            return guard.cancel_event.is_set() or goal_handle.is_cancel_requested

        def work() -> ExecuteSkill.Result:
            result.result = self._run_skill(goal.skill, goal.budget, goal.mode, goal_handle.publish_feedback, cancel)
            return result

        def refuse(code: int, message: str) -> ExecuteSkill.Result:
            result.result = refused_skill(goal.skill, code, message, goal.budget)
            return result
        out = await self._guarded(f"execute {goal.skill[:MAX_TEXT]}", work, refuse)
        self._finish_goal(goal_handle, out.result.cancelled, out.result.reply.code == Reply.OK)
        return out

    @staticmethod
    def _finish_goal(goal_handle: Any, cancelled: bool, ok: bool) -> None:
        if cancelled and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif ok:
            goal_handle.succeed()
        else:
            goal_handle.abort()

    async def _on_propose(self, request: Propose.Request, response: Propose.Response) -> Propose.Response:
        def work() -> Propose.Response:
            assert self.agent is not None and self.port is not None and self.interface is not None
            self._check_request(request.skill, request.mode)
            state = self.port.refresh()
            greedy = self._greedy(request.mode)
            try:
                prop = self.agent.propose(request.skill, state, greedy=greedy)
            except TypeError:  # a learner whose propose has no greedy flag
                prop = self.agent.propose(request.skill, state)
            response.proposal = proposal_msg(request.skill, self.interface, state, prop)
            response.reply = reply(Reply.OK, "")
            return response

        def refuse(code: int, message: str) -> Propose.Response:
            response.reply = reply(code, message)
            return response
        return await self._guarded(f"propose {request.skill[:MAX_TEXT]}", work, refuse)

    def _train(self, steps: int, on_progress: Callable[[int, int], None] | None,
               cancel: Callable[[], bool]) -> TrainReport:
        """Train (worker thread); the typed TrainReport."""
        assert self.agent is not None and self.port is not None
        steps = int(steps) or int(current(self, self.train_param))
        if steps > self.train_param.max:
            raise MepError(f"steps: got {steps}, expected at most {self.train_param.max}")
        saved_at = [0]

        def progress(done: int, total: int) -> None:
            self._feedback("train", done, total)
            if on_progress is not None:
                on_progress(done, total)
            self._publish_library()
            self.autosave.changed(done - saved_at[0])
            saved_at[0] = done
            self._maybe_autosave()

        self.port.refresh()
        self.event_filter = self.train_filter
        try:
            r = self._train_through_outages(steps, progress, cancel)
        finally:
            self.event_filter = self.exec_filter
        self.autosave.changed(int(r.get("steps", 0)) - saved_at[0])
        self._publish_library(force=True)
        return train_report_msg(r, self.agent.skill_names(), getattr(self.agent, "total_steps", 0))

    def _train_through_outages(self, steps: int, progress: Callable[[int, int], None],
                               cancel: Callable[[], bool]) -> dict[str, Any]:
        """``agent.train``, resumed when a step fails because the world does not answer (a cut link).

        The failed step is reported (log and ``skill_server/feedback`` with the reason); the training
        waits up to ``outage_timeout`` s for ``world/observe`` to answer, then trains the remaining
        steps from the world's current state. A step whose request reached the world but whose reply
        was lost comes back on ``world/transitions`` and is learned from there, once.
        """
        assert self.agent is not None and self.port is not None
        total: dict[str, Any] = {"steps": 0, "interruptions": 0}
        t0 = time.perf_counter()
        def overall(done: int, _part: int) -> None:  # progress of the whole training, across its resumptions
            progress(total["steps"] + done, steps)

        while True:
            start = self.port.steps
            try:
                r = self.agent.train(self.port, steps - total["steps"], progress=overall, cancel=cancel)
            except CommunicationError as e:
                total["steps"] += self.port.steps - start
                total["interruptions"] += 1
                msg = f"training step failed: {e}; waiting up to {self.p['outage_timeout']:.0f} s for the world"
                self.get_logger().warning(msg)
                self._feedback("train", total["steps"], steps, msg)
                if not self._await_world(cancel):
                    raise
                self._feedback("train", total["steps"], steps, f"the world answers again: training resumes "
                                                                 f"({steps - total['steps']} steps left)")
                continue
            r["steps"] += total["steps"]
            r["seconds"] = time.perf_counter() - t0
            r["interruptions"] = total["interruptions"]
            return r

    def _await_world(self, cancel: Callable[[], bool]) -> bool:
        """Whether ``world/observe`` answers within ``outage_timeout`` s (False on cancel or time-out)."""
        assert self.port is not None
        end = time.monotonic() + float(self.p["outage_timeout"])
        while time.monotonic() < end and not cancel():
            try:
                self.port.refresh()
                return True
            except CommunicationError:
                continue  # each try waits up to act_timeout
        return False

    async def _on_train(self, request: Train.Request, response: Train.Response) -> Train.Response:
        def work() -> Train.Response:
            response.report = self._train(request.steps, None, self.guard.cancel_event.is_set)
            response.reply = reply(Reply.CANCELLED if response.report.cancelled else Reply.OK,
                                   f"trained {response.report.steps} steps")
            return response

        def refuse(code: int, message: str) -> Train.Response:
            response.reply = reply(code, message)
            return response
        return await self._guarded("train", work, refuse)

    async def _on_train_goal(self, goal_handle: Any) -> TrainAction.Result:
        result = TrainAction.Result()
        guard = self.guard

        def cancel() -> bool:
            return guard.cancel_event.is_set() or goal_handle.is_cancel_requested

        def progress(done: int, total: int) -> None:
            assert self.agent is not None
            snap_arms = sum(len(s.arms) for s in getattr(self.agent, "skills", {}).values())
            goal_handle.publish_feedback(TrainAction.Feedback(done=done, total=total, arms=snap_arms,
                                                              skills=len(self.agent.skill_names())))

        def work() -> TrainAction.Result:
            result.report = self._train(goal_handle.request.steps, progress, cancel)
            result.reply = reply(Reply.CANCELLED if result.report.cancelled else Reply.OK,
                                 f"trained {result.report.steps} steps")
            return result

        def refuse(code: int, message: str) -> TrainAction.Result:
            result.reply = reply(code, message)
            return result
        out = await self._guarded("train", work, refuse)
        self._finish_goal(goal_handle, out.report.cancelled, out.reply.code == Reply.OK)
        return out

    def _on_list(self, request: ListSkills.Request, response: ListSkills.Response) -> ListSkills.Response:
        response.list = SkillList(world=self.interface.name if self.interface else "",
                                  skills=list(self.agent.skill_names()) if self.agent else [],
                                  busy=self.guard.busy(), running=self.guard.running,
                                  observations=self.intake.learned, rejected=self.intake.rejected,
                                  unrecovered=self.intake.unrecovered)
        response.reply = reply(Reply.OK if self.agent else Reply.NO_WORLD, "" if self.agent else "no world yet")
        return response

    async def _on_export_pddl(self, request: ExportPddl.Request, response: ExportPddl.Response) -> ExportPddl.Response:
        """The current learned model as PDDL text at the world's current state (docs/stacks.md)."""
        def work() -> ExportPddl.Response:
            assert self.agent is not None and self.port is not None and self.interface is not None
            model = learned_model(self.interface, self.agent.preconditions)
            try:
                texts = pddl_texts(model, self.port.refresh(), request.goal[:2048], self.interface.goal,
                                   request.durative)
            except UnknownNameError as e:  # a goal feature, not a skill: BAD_REQUEST, not UNKNOWN_SKILL
                raise MepError(str(e)) from None
            response.domain, response.problem, response.left_out = texts.domain, texts.problem, list(texts.left_out)
            response.reply = reply(Reply.OK, "")
            return response

        def refuse(code: int, message: str) -> ExportPddl.Response:
            response.reply = reply(code, message)
            return response
        return await self._guarded("export_pddl", work, refuse)

    async def _on_save(self, request: SaveLibrary.Request, response: SaveLibrary.Response) -> SaveLibrary.Response:
        def work() -> SaveLibrary.Response:
            path = self._save(request.path)
            if path is None:
                response.reply = reply(Reply.CONFIG, "save: no path given and parameter library_path is not set")
            else:
                response.reply, response.path = reply(Reply.OK, f"saved {path}"), str(path)
            return response

        def refuse(code: int, message: str) -> SaveLibrary.Response:
            response.reply = reply(code, message)
            return response
        return await self._guarded("save", work, refuse)

    async def _on_load(self, request: LoadLibrary.Request, response: LoadLibrary.Response) -> LoadLibrary.Response:
        def work() -> LoadLibrary.Response:
            assert self.interface is not None
            target = request.path or self.p["library_path"]
            if not target:
                response.reply = reply(Reply.CONFIG, "load: no path given and parameter library_path is not set")
                return response
            with open_place(target, self.allowed, "library path") as place:  # nothing changes on an error
                agent = load_library(place, self.interface, self.guard.cancel_event.is_set)
                path = place.path
            self._install(agent)
            response.reply, response.path = reply(Reply.OK, f"loaded {path}"), str(path)
            response.skills = len(agent.skill_names())
            return response

        def refuse(code: int, message: str) -> LoadLibrary.Response:
            response.reply = reply(code, message)
            return response
        return await self._guarded("load", work, refuse)

    def _on_cancel(self, request: Cancel.Request, response: Cancel.Response) -> Cancel.Response:
        running = self.guard.cancel()
        response.cancelled = running
        response.reply = reply(Reply.OK, f"cancelling {running}" if running else "nothing to cancel")
        return response


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros skill_server``, ``python -m mep_ros.nodes.skill_server``)."""
    return run(NODE_NAME, SkillServer, args)


if __name__ == "__main__":
    raise SystemExit(main())
