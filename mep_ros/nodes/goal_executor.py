"""goal_executor: pursues a goal by calling the skill server's skill services.

``goal_executor/run`` (Trigger) pursues the goal in parameter ``goal`` (``necklace=1`` or
``a=1,b=1``) within ``max_steps`` primitive steps: for the first unmet goal feature it calls
``skills/<feature>_to_<value>/execute``, re-reads the state, and re-tries (that skill or the
next unmet one) while budget and ``max_attempts`` remain. The reply (and ``goal_executor/result``)
is a GoalResult; ``goal_executor/feedback`` reports each attempt; ``goal_executor/cancel``
stops the run between two skill calls and forwards the cancel to the skill server.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Sequence

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from mep_msgs_py import names
from mep_msgs_py.messages import Feedback, GoalResult, Reply, SkillResult, WorldDescription, encode
from mep_msgs_py.qos import EVENTS
from mep_ros.client import SERVICE_QOS, ServiceCaller
from mep_ros.core.errors import CommunicationError, ConfigError, MepError
from mep_ros.core.world import parse_goal

from ._common import Offload, declare, fail, introspect, reply, run

NODE_NAME = "goal_executor"


class GoalExecutor(Node):
    """The goal executor node."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        declare(self, "goal", "", "goal as feature=0|1[,feature=0|1] ('' = the world's test goal)")
        declare(self, "max_steps", 0, "primitive step budget of one run (0 = the world's episode length)")
        declare(self, "max_attempts", 50, "most skill calls in one run")
        declare(self, "skill_timeout", 60.0, "timeout of one skill call (s)")
        self.introspection = bool(declare(self, "introspection", True, "publish service events for the recorder"))
        self.group = ReentrantCallbackGroup()
        self.busy = threading.Lock()
        self.cancel_event = threading.Event()
        self.runs = 0
        self.pub_feedback = self.create_publisher(String, names.GOAL_EXECUTOR_FEEDBACK, EVENTS)
        self.pub_result = self.create_publisher(String, names.GOAL_EXECUTOR_RESULT, EVENTS)
        for name, cb in ((names.GOAL_EXECUTOR_RUN, self._on_run), (names.GOAL_EXECUTOR_CANCEL, self._on_cancel)):
            srv = self.create_service(Trigger, name, cb, qos_profile=SERVICE_QOS, callback_group=self.group)
            introspect(self, srv, self.introspection)
        self.caller = ServiceCaller(parent=self, name="goal_executor_client")
        self.offload = Offload(self, "goal_executor_worker")
        self.get_logger().info(f"ready (pid {os.getpid()})")

    def _feedback(self, done: int, total: int, message: str, **data: Any) -> None:
        self.pub_feedback.publish(String(data=encode(Feedback(source=NODE_NAME, kind="goal", done=done, total=total,
                                                              message=message, data=data, stamp=time.time()))))

    def _on_cancel(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.busy.locked():
            return reply(response, Reply(ok=True, message="nothing to cancel"), True)
        self.cancel_event.set()
        return reply(response, Reply(ok=True, message="cancelling the goal run"), True)

    async def _on_run(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.busy.acquire(blocking=False):
            return fail(response, "busy: a goal run is in progress", "busy")
        self.cancel_event.clear()
        try:
            return await self.offload.run(lambda: self._run_guarded(response))
        finally:
            self.busy.release()

    def _run_guarded(self, response: Trigger.Response) -> Trigger.Response:
        try:
            return self._run(response)
        except MepError as e:
            return fail(response, f"goal run: {e}", type(e).__name__)
        except Exception as e:  # noqa: BLE001 - answer, never a trace
            self.get_logger().error(f"goal run: internal error {type(e).__name__}: {e}")
            return fail(response, f"goal run: internal error {type(e).__name__}: {e}", "internal")

    def on_shutdown(self) -> None:
        self.cancel_event.set()
        self.offload.shutdown()

    def _run(self, response: Trigger.Response) -> Trigger.Response:
        t0 = time.perf_counter()
        self.runs += 1
        text = str(self.get_parameter("goal").value)
        ok, desc = self.caller.call_json(names.WORLD_DESCRIBE, WorldDescription, timeout=5.0)
        if not isinstance(desc, WorldDescription):
            raise CommunicationError(f"world/describe failed: {getattr(desc, 'message', desc)}")
        goal = parse_goal(text) if text.strip() else {k: int(v) for k, v in desc.goal.items()}
        if not goal:
            raise ConfigError("goal: parameter 'goal' is empty and the world has no test goal")
        unknown = [f for f in goal if f not in desc.features]
        if unknown:
            raise ConfigError(f"goal {text!r}: world {desc.name!r} has no feature {unknown[0]!r}")
        max_steps = int(self.get_parameter("max_steps").value) or int(desc.episode_length)
        max_attempts = int(self.get_parameter("max_attempts").value)
        timeout = float(self.get_parameter("skill_timeout").value)
        index = {f: i for i, f in enumerate(desc.features)}

        def unmet(s: int) -> list[tuple[str, int]]:
            return [(f, v) for f, v in goal.items() if ((s >> index[f]) & 1) != v]

        start = desc.state
        s = start
        steps = 0
        attempts = 0
        called: list[str] = []
        message = "goal reached"
        cancelled = False
        while True:
            todo = unmet(s)
            if not todo:
                message = "goal reached"
                break
            if self.cancel_event.is_set():
                message, cancelled = "cancelled", True
                break
            if steps >= max_steps:
                message = f"step budget of {max_steps} spent"
                break
            if attempts >= max_attempts:
                message = f"{max_attempts} skill calls made without reaching the goal"
                break
            f, v = todo[0]
            skill = names.skill_name(f, v)
            attempts += 1
            called.append(skill)
            self._feedback(steps, max_steps, f"calling {skill}", skill=skill, attempt=attempts)
            ok, msg = self.caller.call_json(names.skill_execute(skill), SkillResult, timeout=timeout,
                                            discovery_timeout=min(timeout, 5.0), cancel=self.cancel_event.is_set)
            if isinstance(msg, SkillResult):
                steps += msg.steps
                s = msg.end_state
                if msg.cancelled:
                    message, cancelled = "cancelled", True
                    break
            else:
                text_msg = getattr(msg, "message", str(msg))
                if "busy" in text_msg:
                    self.caller.spin(0.05)
                    continue
                message = f"{skill}: {text_msg}"
                break
            self._feedback(steps, max_steps, f"{skill}: {msg.message}", skill=skill, success=msg.success)
        success = not unmet(s) and steps <= max_steps
        if not unmet(s) and steps > max_steps:
            message = f"goal reached after {steps} steps, over the budget of {max_steps}"
        res = GoalResult(goal=goal, success=success, steps=steps, skills=tuple(called), attempts=attempts,
                         message=message, cancelled=cancelled, seconds=time.perf_counter() - t0,
                         start_state=start, end_state=s, run=self.runs)
        self.pub_result.publish(String(data=encode(res)))
        return reply(response, res, success)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run mep_ros goal_executor``, ``python -m mep_ros.nodes.goal_executor``)."""
    return run(NODE_NAME, GoalExecutor, args)


if __name__ == "__main__":
    raise SystemExit(main())
