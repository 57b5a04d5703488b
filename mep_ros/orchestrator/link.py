"""The orchestrator's own ROS side: its rclpy context and service caller, training progress,
readiness of the nodes.

A :class:`NodeLink` is made without ROS; :meth:`NodeLink.open` starts its context in the run's
domain. Every wait is bounded and gives up early when ``check`` raises (a node process died).
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable

from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError


class NodeLink:
    """The session's client of the mep nodes under ``namespace``.

    ``say(text, end)`` prints progress; ``tty`` rewrites the training line in place; ``check()``
    raises when a node the run needs is gone (and is called while waiting); ``stop_waiting()``
    says a wait should be abandoned (a node process died).
    """

    def __init__(
        self,
        namespace: str,
        ready_timeout: float,
        say: Callable[..., None],
        tty: bool = False,
        check: Callable[[], None] = lambda: None,
        stop_waiting: Callable[[], bool] = lambda: False,
    ) -> None:
        self.ns = namespace
        self.ready_timeout = ready_timeout
        self.say = say
        self.tty = tty
        self.check = check
        self.stop_waiting = stop_waiting
        self.caller: Any = None
        self.context: Any = None
        self.recorder_topics: list[str] = []
        self._train_pct_said = -1

    def open(self, domain: int, discovery: str) -> None:
        """Start the rclpy context (in ``domain``, with ``discovery``) and the subscriptions to
        progress and recorder."""
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        from mep_msgs.msg import Feedback, RecorderStatus
        from mep_msgs_py.qos import EVENTS, LATCHED
        from mep_ros.client import ServiceCaller

        self.context = rclpy.Context()
        # Python's own SIGINT handling (KeyboardInterrupt), so Ctrl-C stops the nodes in order
        rclpy.init(context=self.context, args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.caller = ServiceCaller(
            context=self.context, name="mep_orchestrator", namespace=self.ns
        )
        self.caller.node.create_subscription(
            Feedback, names.SKILL_SERVER_FEEDBACK, self._on_feedback, EVENTS
        )
        self.caller.node.create_subscription(
            RecorderStatus, "recorder/status", self._on_recorder, LATCHED
        )

    def close(self) -> None:
        if self.caller is not None:
            import rclpy

            self.caller.close()
            rclpy.try_shutdown(context=self.context)
            self.caller = None

    @property
    def node(self) -> Any:
        """The link's rclpy node (for more clients, e.g. a ``SkillClient``); None before
        :meth:`open`."""
        return self.caller.node if self.caller is not None else None

    def _on_feedback(self, fb: Any) -> None:
        if fb.kind == "train" and fb.total:
            pct = 100 * fb.done // fb.total
            line = f"  training: {fb.done:>6}/{fb.total} steps ({pct:3d} %)"
            if self.tty:
                self.say("\r" + line, end="")  # one line, rewritten in place
            elif pct // 20 > self._train_pct_said:
                self._train_pct_said = pct // 20  # a log file gets a line every 20 %
                self.say(line)

    def _on_recorder(self, msg: Any) -> None:
        self.recorder_topics = list(msg.topics)

    def spin(self, seconds: float) -> None:
        self.caller.spin(seconds)

    def call(
        self,
        srv: Any,
        service: str,
        request: Any = None,
        timeout: float = 10.0,
        resend: float | None = None,
    ) -> Any:
        """Call a mep service; a dead node abandons the wait (``check`` raises). ``resend``: see
        ServiceCaller.call."""
        try:
            return self.caller.call(
                srv,
                service,
                request,
                timeout=timeout,
                discovery_timeout=self.ready_timeout,
                cancel=self.stop_waiting,
                resend=resend,
            )
        except CommunicationError:
            self.check()
            raise

    def wait_ready(self, robot: bool, record: bool) -> None:
        """Every node answers (and the recorder records the world topics) within ``ready_timeout``.

        ``robot``: the world is a robot bridge, ready once it reads every feature; ``record``: a
        recorder runs.
        """
        from mep_msgs.srv import (
            Cancel,
            Describe,
            ListSkills,
            Observe,
            Reset,
            Run,
            SaveLibrary,
            Train,
        )

        # every client this run will use, made now: its first call then finds discovery done both
        # ways
        self.caller.prepare(
            (Describe, names.WORLD_DESCRIBE),
            (ListSkills, names.SKILL_SERVER_LIST),
            (Run, names.GOAL_EXECUTOR_RUN),
            (Observe, names.WORLD_OBSERVE),
            (Reset, names.WORLD_RESET),
            (Cancel, names.SKILL_SERVER_CANCEL),
            (Train, names.SKILL_SERVER_TRAIN),
            (SaveLibrary, names.SKILL_SERVER_SAVE),
        )
        t0 = time.monotonic()
        end = t0 + self.ready_timeout
        for srv, svc in (
            (Describe, names.WORLD_DESCRIBE),
            (ListSkills, names.SKILL_SERVER_LIST),
            (Run, names.GOAL_EXECUTOR_RUN),
        ):
            while not self.caller.wait_for(srv, svc, 0.5):
                self.check()
                if time.monotonic() > end:
                    raise CommunicationError(
                        f"{self.ns}/{svc} not available after {self.ready_timeout:.0f} s"
                    )
        while True:  # the skill server has connected to the world (and loaded its library)
            try:
                res = self.call(ListSkills, names.SKILL_SERVER_LIST, timeout=5.0, resend=1.0)
                if res.list.world:
                    break
            except CommunicationError:
                pass
            self.check()
            if time.monotonic() > end:
                raise CommunicationError("skill_server did not connect to the world in time")
            self.caller.spin(0.2)
        while robot:  # the bridge reads every feature of the robot
            res = self.call(Observe, names.WORLD_OBSERVE, timeout=5.0, resend=1.0)
            if res.reply.code == 0:
                break
            self.check()
            if time.monotonic() > end:
                raise CommunicationError(f"the robot is not ready: {res.reply.message}")
            self.caller.spin(0.2)
        if record:
            want = {
                f"{self.ns}/{names.WORLD_TRANSITIONS}",
                f"{self.ns}/{names.SKILL_SERVER_EVENTS}",
                f"{self.ns}/{names.GOAL_EXECUTOR_RESULT}",
            }
            while not want <= set(self.recorder_topics):
                self.check()
                if time.monotonic() > end:
                    raise CommunicationError(
                        f"recorder did not subscribe to {sorted(want - set(self.recorder_topics))}"
                    )
                self.caller.spin(0.1)
            self.caller.spin(0.5)  # let the new subscriptions match their publishers
        self.say(f"  all nodes ready in {time.monotonic() - t0:.1f} s")
