"""skill_server: the MEP learner behind typed ROS 2 services and actions (wiring only).

Services ``skill_server/{execute,propose,train,list,save,load,cancel,export_pddl}``; actions
``skill_server/execute_skill`` (step feedback at most every ``feedback_period``, the last step's
always; cancel at the next step boundary) and ``skill_server/train_skills`` (progress, cancel);
topics ``skill_server/{events,library,feedback,result}`` (the library latched; the result of every
execution). It learns every step of its world (and of its ``peers``) it did not cause, as the world
recorded it (:mod:`mep_ros.ros.world.intake`). What each request does is
:class:`mep_ros.ros.skill.service.SkillService`; its parameters are :mod:`mep_ros.ros.skill.params`,
the port to the world :mod:`mep_ros.ros.world.port`, one request at a time
:mod:`mep_ros.ros.requests.runner`, message conversion :mod:`mep_ros.ros.skill.messages`.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, Sequence

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node

from mep_msgs.action import ExecuteSkill
from mep_msgs.action import Train as TrainAction
from mep_msgs.msg import Reply, SkillList, Transition
from mep_msgs.srv import (
    Cancel,
    Execute,
    ExportPddl,
    ListSkills,
    LoadLibrary,
    Propose,
    SaveLibrary,
    Train,
)
from mep_msgs_py import names
from mep_msgs_py.qos import EVENTS, HINTS
from mep_msgs_py.values import MAX_TEXT, reply
from mep_ros.client import SERVICE_QOS, ServiceCaller
from mep_ros.core.errors import CommunicationError, MepError
from mep_ros.core.learner import MepConfig
from mep_ros.ros.process.params import declare
from mep_ros.ros.process.runtime import (
    RateLimitedLog,
    action_server,
    finish_goal,
    introspect,
    run,
    steady_timer,
)
from mep_ros.ros.requests.runner import RequestRunner, code_of
from mep_ros.ros.requests.slot import RequestSlot
from mep_ros.ros.skill import messages as convert
from mep_ros.ros.skill.autosave import AutosavePolicy
from mep_ros.ros.skill.params import (
    PARAMS,
    RENAMED,
    TRAIN_STEPS,
    LiveParams,
    learner_params,
    static_params,
)
from mep_ros.ros.skill.service import SkillService
from mep_ros.ros.skill.topics import GoalChannel, SkillTopics, TrainProgress
from mep_ros.ros.world.intake import TransitionIntake
from mep_ros.ros.world.port import RosWorldPort, history_fetch

NODE_NAME = "skill_server"


class SkillServer(Node):
    """The skill server node: ROS endpoints wired to a
    :class:`~mep_ros.ros.skill.service.SkillService`."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        p = self.p = declare(self, PARAMS, RENAMED)
        learner = learner_params(p["variant"])
        train_param = next(q for q in learner if q.name == TRAIN_STEPS.name)
        config = MepConfig.from_dict(declare(self, learner))  # ConfigError names the setting
        log = RateLimitedLog(self)
        # one request at a time: the runner admits it, the service polls its cancel
        slot = RequestSlot()
        self.runner = RequestRunner(self, NODE_NAME, slot)
        self.topics = SkillTopics(self, NODE_NAME)
        # the port's private node carries the transitions subscriptions (drained by the worker in a
        # request, by the housekeeping timer when idle); each world's topic is a hint, its
        # world/history what is learned
        self.caller = ServiceCaller(parent=self, name="skill_server_port")
        self.intake = TransitionIntake(self.caller.node, Transition, log, self._feeds(p))
        self.service = SkillService(
            config,
            static_params(p),
            slot=slot,
            intake=self.intake,
            outputs=self.topics,
            log=log,
            autosave=AutosavePolicy(p["autosave_period"], p["autosave_observations"]),
            params=LiveParams(self, train_param),
        )
        self.started = time.monotonic()

        group = ReentrantCallbackGroup()
        guarded = (
            (Execute, names.SKILL_SERVER_EXECUTE, "execute", self._run_skill),
            (Propose, names.SKILL_SERVER_PROPOSE, "propose", self._propose),
            (Train, names.SKILL_SERVER_TRAIN, "train", self._train),
            (SaveLibrary, names.SKILL_SERVER_SAVE, "save", self._save),
            (LoadLibrary, names.SKILL_SERVER_LOAD, "load", self._load),
            (ExportPddl, names.SKILL_SERVER_EXPORT_PDDL, "export_pddl", self._export_pddl),
        )
        for srv_type, name, cb in (
            (ListSkills, names.SKILL_SERVER_LIST, self._on_list),
            (Cancel, names.SKILL_SERVER_CANCEL, self._on_cancel),
            *((t, n, self._serve(what, work)) for t, n, what, work in guarded),
        ):
            srv = self.create_service(
                srv_type, name, cb, qos_profile=SERVICE_QOS, callback_group=group
            )
            introspect(self, srv, p["introspection"])
        self.execute_action = action_server(
            self,
            ExecuteSkill,
            names.SKILL_SERVER_EXECUTE_SKILL,
            self._act("execute", ExecuteSkill.Result, self._run_skill),
            p["result_timeout"],
            callback_group=group,
            feedback_pub_qos_profile=EVENTS,
        )
        self.train_action = action_server(
            self,
            TrainAction,
            names.SKILL_SERVER_TRAIN_SKILLS,
            self._act("train", TrainAction.Result, self._train),
            p["result_timeout"],
            callback_group=group,
        )
        # not on /clock
        steady_timer(
            self, 0.25, self._housekeeping, callback_group=MutuallyExclusiveCallbackGroup()
        )
        self.get_logger().info(f"waiting for the world (world/describe), pid {os.getpid()}")

    # ----------------------------------------------------------------------- the world, topics
    def _feeds(self, p: Any) -> list[tuple[str, str, Any, Any]]:
        """The worlds this server learns from: its own, then its ``peers`` (name, topic, QoS,
        history fetch)."""
        peers = [ns.strip().rstrip("/") for ns in p["peers"].split(",") if ns.strip()]
        own = [
            (
                "",
                names.WORLD_TRANSITIONS,
                HINTS,
                history_fetch(self.caller, names.WORLD_HISTORY, p["act_timeout"]),
            )
        ]
        return own + [
            (
                ns,
                f"{ns}/{names.WORLD_TRANSITIONS}",
                HINTS,
                history_fetch(
                    self.caller, f"{ns}/{names.WORLD_HISTORY}", min(2.0, p["act_timeout"])
                ),
            )
            for ns in peers
        ]

    def _housekeeping(self) -> None:
        """Timer: connect to the world, then (when idle) learn queued transitions, publish,
        autosave."""
        if self.service.agent is not None:
            self.service.tick()
            return
        try:
            port = RosWorldPort.connect(self.caller, self.p["act_timeout"])
            loaded = self.service.connect(port)
        except CommunicationError as e:
            waited = time.monotonic() - self.started
            if self.p["world_timeout"] and waited > self.p["world_timeout"]:
                raise CommunicationError(
                    f"no world answered world/describe within {waited:.1f} s "
                    f"(parameter world_timeout = {self.p['world_timeout']} s): {e}"
                ) from e
            return
        iface, n = port.interface, len(self.service.agent.skill_names())
        if loaded:
            self.get_logger().info(f"loaded library {self.p['library_path']}: {n} skills")
        self.get_logger().info(
            f"world {iface.name!r} ({iface.n_features} features, {iface.n_actions} actions): {n} "
            "skills"
        )

    def on_shutdown(self) -> None:
        """Stop a running request, then save the library (called by main)."""
        if not self.runner.shutdown(timeout=10.0):
            print("skill_server: a request did not stop within 10 s; library not saved", flush=True)
            return
        try:
            if self.service.final_save():
                print(f"skill_server: saved library {self.p['library_path']}", flush=True)
        except (OSError, MepError) as e:
            print(f"skill_server: could not save library: {e}", flush=True)

    # ----------------------------------------------------------------------- requests
    def _serve(self, what: str, work: Callable[..., Any]) -> Callable[[Any, Any], Any]:
        """A service callback running ``work(request, response)`` as a guarded request."""

        async def callback(request: Any, response: Any) -> Any:
            return await self._guarded(what, lambda: work(request, response), response, request)

        return callback

    def _act(self, what: str, result_type: Any, work: Callable[..., Any]) -> Callable[[Any], Any]:
        """An action's callback running ``work(goal, result, goal_handle)`` as a guarded request
        (every goal is accepted: a busy server answers it with a BUSY result); it ends canceled,
        succeeded or aborted."""

        async def callback(goal_handle: Any) -> Any:
            goal, result = goal_handle.request, result_type()
            out = await self._guarded(what, lambda: work(goal, result, goal_handle), result, goal)
            report, status = (
                (out.result, out.result)
                if isinstance(out, ExecuteSkill.Result)
                else (out.report, out)
            )
            finish_goal(goal_handle, report.cancelled, status.reply.code == Reply.OK)
            return out

        return callback

    async def _guarded(self, what: str, work: Callable[[], Any], out: Any, request: Any) -> Any:
        """``work()`` as request ``what``, or ``out`` refused: its reply (an execution's: its
        result) set."""

        def refuse(code: int, message: str) -> Any:
            if isinstance(out, (Execute.Response, ExecuteSkill.Result)):
                out.result = convert.refused_skill(request.skill, code, message, request.budget)
            else:
                out.reply = reply(code, message)
            return out

        if self.service.agent is None:
            return refuse(Reply.NO_WORLD, "no world yet: waiting for world/describe")
        if what in ("execute", "propose"):
            what = f"{what} {request.skill[:MAX_TEXT]}"
        return await self.runner.run(
            what, work, refuse, before=self.service.before, after=self.service.after
        )

    def _run_skill(self, goal: Any, out: Any, goal_handle: Any = None) -> Any:
        """Execute the requested skill (worker thread): ``out.result``, also published on
        skill_server/result."""
        s = self.service
        goal_ch = (
            None
            if goal_handle is None
            else GoalChannel(goal_handle, self.runner.slot, s.interface.n_features)
        )
        ex = s.execute(
            goal.skill,
            goal.budget,
            goal.mode,
            goal_ch and goal_ch.step,
            goal_ch and goal_ch.cancelled,
            getattr(goal, "action", ""),
        )
        out.result = convert.skill_result_msg(
            ex.result,
            s.interface,
            ex.budget,
            ex.seconds,
            None if ex.error is None else code_of(ex.error),
        )
        self.topics.result(out.result)
        if out.result.cancelled:
            self.get_logger().info(
                f"execute {goal.skill[:MAX_TEXT]}: cancelled after {out.result.steps} step(s)"
            )
        return out

    def _propose(self, request: Propose.Request, response: Propose.Response) -> Propose.Response:
        state, prop = self.service.propose(request.skill, request.mode)
        response.proposal = convert.proposal_msg(request.skill, self.service.interface, state, prop)
        response.reply = reply(Reply.OK, "")
        return response

    def _train(self, request: Any, out: Any, goal_handle: Any = None) -> Any:
        """Train (worker thread): ``out`` with its report and reply (a goal's progress as its
        feedback)."""
        s = self.service
        until = convert.read_train_stop(request)
        if goal_handle is None:
            r = s.train(request.steps, None, None, until)
        else:
            goal_ch = GoalChannel(goal_handle, self.runner.slot)
            r = s.train(
                request.steps, TrainProgress(goal_handle, s.agent), goal_ch.cancelled, until
            )
        out.report = convert.train_report_msg(r, s.agent.skill_names(), s.agent.total_steps)
        out.reply = reply(
            Reply.CANCELLED if out.report.cancelled else Reply.OK,
            f"trained {out.report.steps} steps (stopped: {out.report.stopped_because})",
        )
        return out

    def _on_list(
        self, request: ListSkills.Request, response: ListSkills.Response
    ) -> ListSkills.Response:
        s = self.service
        response.list = SkillList(
            world=s.interface.name if s.interface else "",
            skills=list(s.agent.skill_names()) if s.agent else [],
            busy=self.runner.busy(),
            running=self.runner.running,
            observations=self.intake.learned,
            rejected=self.intake.rejected,
            unrecovered=self.intake.unrecovered,
        )
        response.reply = reply(
            Reply.OK if s.agent else Reply.NO_WORLD, "" if s.agent else "no world yet"
        )
        return response

    def _export_pddl(
        self, request: ExportPddl.Request, response: ExportPddl.Response
    ) -> ExportPddl.Response:
        """The current learned model as PDDL text at the world's current state (docs/stacks.md)."""
        texts = self.service.export_pddl(request.goal, request.durative)
        response.domain, response.problem, response.left_out = (
            texts.domain,
            texts.problem,
            list(texts.left_out),
        )
        response.reply = reply(Reply.OK, "")
        return response

    def _save(
        self, request: SaveLibrary.Request, response: SaveLibrary.Response
    ) -> SaveLibrary.Response:
        path = self.service.save(request.path)
        if path is None:
            response.reply = reply(
                Reply.CONFIG, "save: no path given and parameter library_path is not set"
            )
        else:
            response.reply, response.path = reply(Reply.OK, f"saved {path}"), str(path)
        return response

    def _load(
        self, request: LoadLibrary.Request, response: LoadLibrary.Response
    ) -> LoadLibrary.Response:
        loaded = self.service.load(request.path)
        if loaded is None:
            response.reply = reply(
                Reply.CONFIG, "load: no path given and parameter library_path is not set"
            )
        else:
            response.reply, response.path, response.skills = (
                reply(Reply.OK, f"loaded {loaded[0]}"),
                str(loaded[0]),
                loaded[1],
            )
        return response

    def _on_cancel(self, request: Cancel.Request, response: Cancel.Response) -> Cancel.Response:
        response.cancelled = running = self.runner.cancel()
        response.reply = reply(
            Reply.OK, f"cancelling {running}" if running else "nothing to cancel"
        )
        return response


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros skill_server``, ``python -m mep_ros.nodes.skill_server``)."""
    return run(NODE_NAME, SkillServer, args)


if __name__ == "__main__":
    raise SystemExit(main())
