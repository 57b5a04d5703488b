"""Drive a mep session whose nodes run on other (simulated) hosts: the orchestrator's train and evaluate, no children.

``drive.py [--robots N | --slow-execution DELAY] OPTIONS_JSON``: the fields of
:class:`mep_ros.orchestrator.session.Options` as JSON. The
session's domain and discovery come from the environment (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``) like any node's; results go to
``OUT/results.json`` exactly as ``mep run`` writes them. The nodes' command lines come from
:func:`node_commands`, so they get the same parameters ``mep run`` gives them.

``--slow-execution DELAY``: after training, one skill execution with world_sim's ``step_delay`` set
to DELAY s (a slow robot, so a link cut can land inside it), then the same skill at full speed
again, before the evaluation episodes (see :meth:`RemoteSession.slow_execution`).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError
from mep_ros.orchestrator.fleet import Fleet, RobotSession
from mep_ros.orchestrator.session import Options, Session

#: the reset seed of the executions (the same start state and noise for the probe and the slow run)
EXEC_SEED = 7
#: the slow execution must still be running when the cut lands (the cut follows its first feedback)
MIN_STEPS = 4


class RemoteSession(Session):
    """A session that starts and stops no node: they run elsewhere."""

    slow_delay = 0.0  #: > 0: :meth:`slow_execution` after training

    def _train(self) -> None:
        super()._train()
        if self.slow_delay > 0:
            self.slow_execution(self.slow_delay)

    def _step_delay(self, seconds: float) -> None:
        """Set world_sim's ``step_delay`` (its parameter service, as ``ros2 param set`` would)."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        req = SetParameters.Request(parameters=[Parameter(name="step_delay", value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=float(seconds)))])
        res = self.call(SetParameters, "world_sim/set_parameters", req, timeout=10.0)
        if not res.results[0].successful:
            raise CommunicationError(f"world_sim refused step_delay {seconds}: {res.results[0].reason}")
        self.say(f"  world_sim step_delay = {seconds} s")

    def _execute(self, client: Any, phase: str, skill: str, feedback: bool = False,
                 timeout: float = 60.0) -> dict[str, Any]:
        """Reset (seed EXEC_SEED), run ``skill`` through the ExecuteSkill action; the outcome as the client saw it."""
        from mep_msgs.msg import Reply
        from mep_msgs.srv import Reset

        self.call(Reset, names.WORLD_RESET, Reset.Request(seed=EXEC_SEED), timeout=10.0)

        def on_feedback(fb: Any) -> None:
            self.say(f"  {phase} execution feedback: {fb.steps_done}/{fb.budget} {fb.element or fb.action}")

        t0 = time.monotonic()
        call = client.execute_async(skill, feedback_cb=on_feedback if feedback else None, timeout=10.0)
        row: dict[str, Any] = {"phase": phase, "skill": skill}
        try:
            r = call.result(timeout)
        except CommunicationError as e:  # the server (or the link to it) never answered: say so, do not hang
            row.update(outcome="no result", message=str(e), steps=0, wall=round(time.monotonic() - t0, 2))
            self.say(f"  {phase} execution of {skill}: no result within {timeout:.0f} s")
            return row
        row.update(outcome="result", code=int(r.reply.code), ok=r.reply.code == Reply.OK, success=bool(r.success),
                   message=str(r.reply.message), steps=int(r.steps), seconds=round(float(r.seconds), 2),
                   wall=round(time.monotonic() - t0, 2), feedbacks=call.feedbacks)
        self.say(f"  {phase} execution of {skill}: code {row['code']}, {row['steps']} steps, server "
                 f"{row['seconds']} s, client {row['wall']} s: {row['message']}")
        return row

    def slow_execution(self, delay: float) -> None:
        """A skill execution on a slow world (``step_delay`` = ``delay``), then the same at full speed.

        The skill: the first (in name order) that, at full speed from the reset of seed EXEC_SEED,
        reaches its effect in at least MIN_STEPS steps (seeds fixed: the same choice every run).
        Every execution is in ``results["executions"]`` (its steps count in the transitions check).
        """
        from mep_ros.client import SkillClient

        client = SkillClient(self.caller.node, server_timeout=10.0)
        rows: list[dict[str, Any]] = []
        self.results["executions"] = rows
        try:
            chosen = ""
            for skill in client.list_skills():
                rows.append(self._execute(client, "probe", skill))
                if rows[-1].get("success") and rows[-1]["steps"] >= MIN_STEPS:
                    chosen = skill
                    break
            if not chosen:
                raise CommunicationError(f"no skill reaches its effect in >= {MIN_STEPS} steps: nothing to slow down")
            self._step_delay(delay)
            rows.append(self._execute(client, "slow", chosen, feedback=True))
            self._step_delay(0.0)
            rows.append(self._execute(client, "after", chosen, feedback=True))
        finally:
            client.close()

    def start_children(self) -> None:
        return None

    def stop_children(self) -> None:
        return None

    def _experiment(self) -> int:
        """The run, then what the checks need: transitions the server learned from the topic, the world's seq."""
        from mep_msgs.srv import ListSkills, Observe

        code = super()._experiment()
        self.results["observations"] = int(self._again(ListSkills, names.SKILL_SERVER_LIST).list.observations)
        self.results["world_seq"] = int(self._again(Observe, names.WORLD_OBSERVE).state.seq)
        return code

    def _again(self, srv: type, service: str, tries: int = 3) -> object:
        """An idempotent call, tried again when its reply is lost (a lossy link)."""
        for i in range(tries):
            try:
                return self.call(srv, service, timeout=10.0)
            except CommunicationError:
                if i == tries - 1:
                    raise
        raise AssertionError("unreachable")


class RemoteRobotSession(RobotSession):
    """One robot of a fleet whose nodes run elsewhere."""

    def start_children(self) -> None:
        return None

    def stop_children(self) -> None:
        return None


def fleet_node_commands(opts: Options, robots: int, directory: Path) -> list[dict[str, list[str]]]:
    """The command lines ``mep run --robots N`` would use, robot by robot (namespace, seed, peers)."""
    fleet = Fleet(Options(**{**opts.__dict__, "out": str(directory)}), robots)
    return [{name: s._cmd(name) for name in ("recorder", "world_sim", "skill_server", "goal_executor")}
            for s in fleet.sessions]


def node_commands(opts: Options, directory: Path) -> dict[str, list[str]]:
    """The command line ``mep run`` would use for every node (their library, bag and logs under ``directory``)."""
    planner = Session(Options(**{**opts.__dict__, "out": str(directory)}))
    return {name: planner._cmd(name) for name in ("recorder", "world_sim", "skill_server", "goal_executor")}


def main(argv: list[str]) -> int:
    """``drive.py OPTIONS_JSON`` (one robot) or ``drive.py --robots N OPTIONS_JSON`` (a fleet)."""
    robots = int(argv[1]) if argv[0] == "--robots" else 0
    slow = float(argv[1]) if argv[0] == "--slow-execution" else 0.0
    fields = json.loads(argv[-1])
    fields.setdefault("discovery", os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"))
    fields.setdefault("domain_id", int(os.environ["ROS_DOMAIN_ID"]))
    if robots:
        return Fleet(Options(**fields), robots, session_cls=RemoteRobotSession).run()
    session = RemoteSession(Options(**fields))
    session.slow_delay = slow
    return session.run()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
