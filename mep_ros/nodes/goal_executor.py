"""goal_executor: pursues a goal by calling the skill server's skills, within a step budget.

Service ``goal_executor/run`` (Run: goal, budget) and action ``goal_executor/run_goal`` (RunGoal:
feedback per skill call, cancel between steps) pursue a goal with the core goal loop
(:func:`mep_ros.core.goal_loop.pursue_goal`), the learner's own route: before every call it plans
over the learned model of the newest ``skill_server/library`` snapshot
(:func:`mep_ros.core.model_plan.next_step`) and calls ``skill_server/execute`` for the skill
``<feature>_to_<value>`` of the literal the first planned action serves, naming that action (the
first unmet goal literal where the model has no plan), with the *remaining* budget, re-reads
the state from the result, and plans again while budget and
``max_attempts`` remain, so a run never takes more primitive steps than its budget. A skill server
busy with another request (a training) is waited for at most ``busy_timeout`` seconds in all, then
the run ends with ``BUSY`` and the server's reason. The result
(also on ``goal_executor/result``) is a GoalResult; ``goal_executor/feedback`` reports each
attempt; ``goal_executor/cancel`` stops the run and forwards the cancel to the skill server.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, Sequence

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from mep_msgs.action import RunGoal
from mep_msgs.msg import Feedback, GoalResult, LibrarySnapshot, Reply
from mep_msgs.srv import Cancel, Execute, Run
from mep_msgs_py import names
from mep_msgs_py.qos import EVENTS, LATCHED
from mep_msgs_py.values import (
    assignment,
    bits_to_values,
    feature_values,
    reply,
    stamp,
    values_to_bits,
)
from mep_ros.client import SERVICE_QOS, ServiceCaller
from mep_ros.core.errors import ConfigError
from mep_ros.core.goal_loop import Attempt, GoalRun, pursue_goal
from mep_ros.core.model_plan import ActionModel, next_step
from mep_ros.core.naming import skill_name
from mep_ros.core.params import flag, integer, number, text
from mep_ros.core.world import parse_goal
from mep_ros.ros.process.params import RESULT_TIMEOUT, Param, declare
from mep_ros.ros.process.runtime import action_server, introspect, run
from mep_ros.ros.requests.runner import BusyWait, RequestRunner
from mep_ros.ros.skill.messages import model_conditions, refused_goal
from mep_ros.ros.world.port import describe

NODE_NAME = "goal_executor"

PARAMS = (
    Param(
        "goal", text("", "default goal as feature=0|1[,feature=0|1] ('' = the world's test goal)")
    ),
    Param(
        "max_steps",
        integer(
            0,
            "default primitive step budget of one run (0 = the world's episode length)",
            min=0,
            max=10**6,
        ),
    ),
    Param("max_attempts", integer(50, "most skill calls in one run", min=1, max=10**5)),
    Param("skill_timeout", number(60.0, "timeout of one skill call (s)", min=0.1, max=86400.0)),
    Param(
        "busy_timeout",
        number(
            10.0,
            "longest a run waits in all for a skill server busy with another request "
            "(s), then it ends with BUSY and the server's reason (0 = at the first BUSY)",
            min=0.0,
            max=86400.0,
        ),
    ),
    Param("introspection", flag(True, "publish service events for the recorder")),
    RESULT_TIMEOUT,
)


class GoalExecutor(Node):
    """The goal executor node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.p = declare(self, PARAMS)
        if self.p["goal"].strip():
            parse_goal(self.p["goal"])  # ConfigError at start, naming the text
        self.group = ReentrantCallbackGroup()
        self.runner = RequestRunner(self, NODE_NAME)
        self.runs = 0
        self.pub_feedback = self.create_publisher(Feedback, names.GOAL_EXECUTOR_FEEDBACK, EVENTS)
        self.pub_result = self.create_publisher(GoalResult, names.GOAL_EXECUTOR_RESULT, EVENTS)
        for srv_type, name, cb in (
            (Run, names.GOAL_EXECUTOR_RUN, self._on_run),
            (Cancel, names.GOAL_EXECUTOR_CANCEL, self._on_cancel),
        ):
            srv = self.create_service(
                srv_type, name, cb, qos_profile=SERVICE_QOS, callback_group=self.group
            )
            introspect(self, srv, self.p["introspection"])
        self.action = action_server(
            self,
            RunGoal,
            names.GOAL_EXECUTOR_RUN_GOAL,
            self._on_goal_run,
            self.p["result_timeout"],
            lambda _gh: self._cancel(),
            callback_group=self.group,
        )
        self.library: LibrarySnapshot | None = (
            None  # the newest learned model, planned over before each call
        )
        self.create_subscription(
            LibrarySnapshot,
            names.SKILL_SERVER_LIBRARY,
            self._on_library,
            LATCHED,
            callback_group=self.group,
        )
        self.caller = ServiceCaller(parent=self, name="goal_executor_client")
        # a second caller: the first is busy inside the worker's skill call when a cancel comes
        self.cancel_caller = ServiceCaller(parent=self, name="goal_executor_cancel")
        self.get_logger().info(f"ready (pid {os.getpid()})")

    def on_shutdown(self) -> None:
        self.runner.shutdown(timeout=5.0)

    def _cancel(self) -> str:
        """Stop the running goal and the skill it is running; what was running."""
        running = self.runner.cancel()
        if running:
            try:
                self.cancel_caller.call(
                    Cancel, names.SKILL_SERVER_CANCEL, timeout=2.0, discovery_timeout=0.5
                )
            except Exception as e:  # the run stops at its next step boundary anyway
                self.get_logger().warning(f"forwarding the cancel to the skill server failed: {e}")
        return running

    def _on_cancel(self, request: Cancel.Request, response: Cancel.Response) -> Cancel.Response:
        running = self._cancel()
        response.cancelled = running
        response.reply = reply(
            Reply.OK, f"cancelling {running}" if running else "nothing to cancel"
        )
        return response

    async def _on_run(self, request: Run.Request, response: Run.Response) -> Run.Response:
        response.result = await self._guarded(
            request.goal, request.budget, None, self.runner.cancel_event.is_set
        )
        return response

    async def _on_goal_run(self, goal_handle: Any) -> RunGoal.Result:
        runner = self.runner

        def cancel() -> bool:
            return runner.cancel_event.is_set() or goal_handle.is_cancel_requested

        res = RunGoal.Result()
        res.result = await self._guarded(
            goal_handle.request.goal,
            goal_handle.request.budget,
            goal_handle.publish_feedback,
            cancel,
        )
        if res.result.cancelled and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif res.result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return res

    async def _guarded(
        self,
        goal: Sequence[Any],
        budget: int,
        on_feedback: Callable[[Any], None] | None,
        cancel: Callable[[], bool],
    ) -> GoalResult:
        def refuse(code: int, message: str) -> GoalResult:
            return refused_goal(code, message, goal, budget, self.runs)

        return await self.runner.run(
            "goal run", lambda: self._pursue(goal, budget, on_feedback, cancel), refuse
        )

    def _on_library(self, msg: LibrarySnapshot) -> None:
        self.library = msg

    def _feedback(self, done: int, total: int, message: str) -> None:
        self.pub_feedback.publish(
            Feedback(
                stamp=stamp(),
                source=NODE_NAME,
                kind="goal",
                done=int(done),
                total=int(total),
                message=message[:1000],
            )
        )

    def _goal_of(self, goal_msg: Sequence[Any], iface: Any) -> dict[str, int]:
        """The goal of a run: the request's, else parameter ``goal``, else the world's test goal
        (ConfigError when there is none, or it names a feature the world does not have)."""
        if goal_msg:
            goal = assignment(goal_msg, iface.features, "goal")
        elif self.p["goal"].strip():
            goal = parse_goal(self.p["goal"])
        else:
            goal = dict(iface.goal)
        if not goal:
            raise ConfigError(
                "goal: the request's goal is empty, parameter goal is empty and the world has no "
                "test goal"
            )
        unknown = [f for f in goal if f not in iface.features]
        if unknown:
            raise ConfigError(f"goal: world {iface.name!r} has no feature {unknown[0]!r}")
        return goal

    def _pursue(
        self,
        goal_msg: Sequence[Any],
        budget: int,
        on_feedback: Callable[[Any], None] | None,
        cancel: Callable[[], bool],
    ) -> GoalResult:
        """The goal run (worker thread)."""
        t0 = time.perf_counter()
        self.runs += 1
        iface, desc = describe(self.caller, timeout=5.0)
        goal = self._goal_of(goal_msg, iface)
        max_steps = int(budget) or self.p["max_steps"] or int(iface.episode_length)
        feats, n = iface.features, iface.n_features
        lits = [(feats.index(f), int(v)) for f, v in goal.items()]
        start = values_to_bits(desc.state, n, "description.state")
        busy = BusyWait(self.p["busy_timeout"])
        # the code and message of a run the server ended (BUSY, an error)
        failure: list[tuple[int, str]] = []
        # (planned action, state) of calls that did not reach their effect
        failed: list[tuple[int, int]] = []

        def stopped(run: GoalRun) -> str | None:
            if cancel():
                return "cancelled"
            return "budget" if run.steps >= max_steps else None

        def choose(
            unmet: list[tuple[int, int]], run: GoalRun
        ) -> tuple[tuple[int, int], int] | None:
            snap = self.library
            if snap is None or snap.world != iface.name:
                return None
            conds = model_conditions(snap, iface.actions, feats)
            if conds is None:
                return None

            def weak() -> ActionModel:
                return ActionModel.of(
                    iface.effects, model_conditions(snap, iface.actions, feats, 1)
                )

            model = ActionModel.of(iface.effects, conds)
            return next_step(model, run.state, lits, avoid=failed, fallback=weak)

        def attempt(lit: tuple[int, int], run: GoalRun) -> Attempt:
            skill = skill_name(feats[lit[0]], lit[1])
            action = iface.actions[run.planned] if run.planned is not None else ""
            while True:
                self._feedback(run.steps, max_steps, f"calling {skill}")
                res = self.caller.call(
                    Execute,
                    names.SKILL_SERVER_EXECUTE,
                    Execute.Request(skill=skill, budget=max_steps - run.steps, action=action),
                    timeout=self.p["skill_timeout"],
                    discovery_timeout=min(self.p["skill_timeout"], 5.0),
                ).result
                if res.reply.code != Reply.BUSY:
                    break
                # someone else's request: wait a moment and try again (not an attempt), within
                # busy_timeout
                if busy.spent(res.reply.message):
                    failure.append((Reply.BUSY, busy.reason()))
                    return Attempt(run.state, 0, stop="server", made=False)
                self.caller.spin(busy.pause())
                if cancel():
                    return Attempt(run.state, 0, stop="cancelled", made=False)
            # its steps count also when the world stopped answering (WORLD_ERROR)
            if res.reply.code not in (Reply.OK, Reply.FAILED, Reply.CANCELLED):
                failure.append((res.reply.code, f"{skill}: {res.reply.message}"))
                return Attempt(run.state, res.steps, stop="server")
            state = (
                values_to_bits(res.end_state, n, "result.end_state")
                if len(res.end_state)
                else run.state
            )
            steps = run.steps + res.steps
            if on_feedback is not None:
                unmet = [(feats[f], v) for f, v in lits if ((state >> f) & 1) != v]
                on_feedback(
                    RunGoal.Feedback(
                        attempt=run.attempts,
                        steps_done=steps,
                        budget=max_steps,
                        skill=skill,
                        skill_success=res.success,
                        unmet=feature_values(unmet),
                    )
                )
            self._feedback(steps, max_steps, f"{skill}: {res.reply.message}")
            if run.planned is not None and not res.success:
                failed.append((run.planned, run.state))
            return Attempt(
                state, res.steps, res.success, stop="cancelled" if res.cancelled else None
            )

        run = pursue_goal(
            lits,
            start,
            attempt,
            stopped=stopped,
            max_attempts=self.p["max_attempts"],
            choose=choose,
        )
        code, message = {
            "reached": (Reply.OK, "goal reached"),
            "cancelled": (Reply.CANCELLED, "cancelled"),
            "budget": (Reply.FAILED, f"step budget of {max_steps} spent"),
            "attempts": (
                Reply.FAILED,
                f"{run.attempts} skill calls made without reaching the goal",
            ),
        }.get(run.stop) or failure[0]
        result = GoalResult(
            reply=reply(code, message),
            goal=feature_values(goal),
            success=not run.unmet(lits),
            steps=run.steps,
            budget=max_steps,
            attempts=run.attempts,
            skills=[skill_name(feats[f], v) for f, v in run.called],
            cancelled=run.stop == "cancelled",
            seconds=time.perf_counter() - t0,
            start_state=bits_to_values(start, n),
            end_state=bits_to_values(run.state, n),
            run=self.runs,
        )
        self.pub_result.publish(result)
        return result


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros goal_executor``, ``python -m
    mep_ros.nodes.goal_executor``)."""
    return run(NODE_NAME, GoalExecutor, args)


if __name__ == "__main__":
    raise SystemExit(main())
