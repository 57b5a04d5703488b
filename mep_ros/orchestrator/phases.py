"""The phases of a session after its nodes are ready: train (through restarts of the skill
server), reset the world, evaluate episodes, or serve the skills until Ctrl-C.

:class:`Phases` is a part of :class:`~mep_ros.orchestrator.session.Session`: its methods use the
session's options, robot, link, ``call``, ``check``, ``say``, results and hooks.
"""

from __future__ import annotations

import time
from typing import Any

from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError, MepError

from . import report
from .supervision import ChildDied


class Phases:
    """Train, reset, evaluate and serve, as methods of a session."""

    def reset(self, tries: int = 3) -> Any:
        """``world/reset`` (a new episode), tried again when its reply is lost (a lossy link): a
        reset is idempotent here."""
        from mep_msgs.srv import Reset

        for i in range(tries):
            try:
                return self.call(Reset, names.WORLD_RESET, timeout=10.0).state
            except ChildDied:
                raise
            except CommunicationError:
                if i == tries - 1:
                    raise
                self.say("  world/reset did not answer; trying again")
        raise AssertionError("unreachable")

    def _stop_running_request(self, timeout: float = 30.0) -> None:
        """Cancel what the skill server still runs for an abandoned call and wait until it is
        free."""
        from mep_msgs.srv import Cancel, ListSkills

        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if not self.call(
                ListSkills, names.SKILL_SERVER_LIST, timeout=5.0, resend=1.0
            ).list.busy:
                return
            self.call(Cancel, names.SKILL_SERVER_CANCEL, timeout=5.0)
            self.link.spin(0.2)
        raise CommunicationError(f"skill_server still busy {timeout:.0f} s after cancel")

    def _call_train(self, steps: int) -> Any:
        """``skill_server/train`` (a robot file's ``minutes``: the server's parameter
        ``train_seconds``, a stop rule of the training itself)."""
        from mep_msgs.srv import Train
        from mep_ros.client import train_request

        o = self.options
        # None: the server's parameter
        request = train_request(steps, True if o.until_learned else None)
        return self.call(Train, names.SKILL_SERVER_TRAIN, request, o.train_timeout)

    def train(self) -> None:
        """Train for ``train_steps`` (through skill server restarts with ``--restart``), reset the
        world, then run the ``after_training`` hook. ``results["train"]``: steps, arms, skills,
        seconds, why it stopped."""
        from mep_msgs.msg import Reply

        o = self.options
        t0 = time.monotonic()
        for attempt in range(4):
            try:
                res = self._call_train(o.train_steps)
                break
            except ChildDied:
                if attempt == 3 or not o.restart:
                    raise
                self.wait_ready()  # the restarted skill server loaded the last autosaved library
                # another child died: the server still trains the old call
                self._stop_running_request()
                self.say("  training again after the restart")
        self.say("")
        if res.reply.code != Reply.OK:
            raise MepError(f"training failed: {res.reply.message}")
        # the server's reason: budget, learned, time (the robot file's minutes) or cancelled
        stop = res.report.stopped_because
        if stop == "time":
            minutes = self.robot.training.minutes if self.robot else 0.0
            self.say(f"  training stopped at the robot file's time budget ({minutes:g} min)")
        self.results["train"] = report.train_row(res.report, time.monotonic() - t0, stop)
        self.say(report.train_line(self.results["train"]))
        state = self.reset()
        self.say(
            f"  world reset after training (training left it wherever it ended): "
            f"{len(state.true_features)} of {len(state.values)} features true"
        )
        if self.after_training is not None:
            self.after_training(self)

    def evaluate(self) -> int:
        """``episodes`` evaluation episodes (each: reset, ``goal_executor/run``), the summary, the
        library saved, then the ``after_evaluation`` hook. ``results["episodes"]``: one row each."""
        from mep_msgs.srv import Run, SaveLibrary

        o = self.options
        for k, v in self._fields().items():
            self.results.setdefault(k, v)
        self.say("  " + report.HEADER)
        wins = 0
        for ep in range(o.episodes):
            for attempt in range(2):
                try:
                    self.reset()
                    res = self.call(
                        Run, names.GOAL_EXECUTOR_RUN, Run.Request(), o.episode_timeout
                    ).result
                    break
                except ChildDied:
                    if attempt or not o.restart:
                        raise
                    self.wait_ready()
            row = report.episode_row(ep, res)
            wins += row["success"]
            self.results["episodes"].append(row)
            self.say("  " + report.episode_line(row, wins))
        s = report.summary(self.results["episodes"])
        self.results.update(s)
        if o.episodes:
            self.say("  " + report.summary_line(s, o.episodes))
        self.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30.0, resend=2.0)
        self.results["status"] = "ok"
        if self.after_evaluation is not None:
            self.after_evaluation(self)
        return 0

    def serve(self) -> None:
        """Save the library, print the names a task stack calls, keep the skills up until Ctrl-C (or
        a node dies)."""
        from mep_msgs.srv import ListSkills, SaveLibrary

        skills = list(
            self.call(ListSkills, names.SKILL_SERVER_LIST, timeout=10.0, resend=1.0).list.skills
        )
        self.call(SaveLibrary, names.SKILL_SERVER_SAVE, timeout=30.0, resend=2.0)
        self.say(
            f"\nserving {len(skills)} skills of world {self.world} on ROS_DOMAIN_ID={self.domain} "
            f"(ROS_AUTOMATIC_DISCOVERY_RANGE={self.options.discovery}); Ctrl-C stops"
        )
        for line in report.serve_lines(self.ns, skills):
            self.say(line)
        self.results["skills"] = skills
        self.results["status"] = "serving"
        while True:
            self.check()
            self.link.spin(0.5)
