"""Drive a mep session whose nodes run on other (simulated) hosts: the orchestrator's attach mode,
no children.

``drive.py [--robots N | --slow-execution DELAY] OPTIONS_JSON``: the fields of
:class:`mep_ros.orchestrator.Options` as JSON, the same ones the nodes' command lines were made
from (:func:`mep_ros.orchestrator.node_commands`). The session's domain and discovery come from
the environment (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``) like
any node's; results go to ``OUT/results.json`` exactly as ``mep run`` writes them, with what the
checks need added after the evaluation (:func:`counts`).

``--slow-execution DELAY``: after training, one skill execution with world_sim's ``step_delay`` set
to DELAY s (a slow robot, so a link cut can land inside it), then the same skill at full speed
again, before the evaluation episodes (:func:`slow_execution`, the session's ``after_training``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from typing import Any

from mep_msgs_py import names
from mep_ros.core.errors import CommunicationError
from mep_ros.orchestrator import Fleet, Hook, Options, Session

#: the reset seed of the executions (the same start state and noise for the probe and the slow run)
EXEC_SEED = 7
#: the slow execution must still be running when the cut lands (the cut follows its first feedback)
MIN_STEPS = 4


def _again(session: Session, srv: type, service: str, tries: int = 3) -> Any:
    """An idempotent call, tried again when its reply is lost (a lossy link)."""
    for i in range(tries):
        try:
            return session.call(srv, service, timeout=10.0)
        except CommunicationError:
            if i == tries - 1:
                raise
    raise AssertionError("unreachable")


def counts(session: Session) -> None:
    """``after_evaluation``: transitions the server learned from the topic (``observations``), the
    world's seq."""
    from mep_msgs.srv import ListSkills, Observe

    session.results["observations"] = int(
        _again(session, ListSkills, names.SKILL_SERVER_LIST).list.observations
    )
    session.results["world_seq"] = int(_again(session, Observe, names.WORLD_OBSERVE).state.seq)


def _step_delay(session: Session, seconds: float) -> None:
    """Set world_sim's ``step_delay`` (its parameter service, as ``ros2 param set`` would)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    req = SetParameters.Request(
        parameters=[
            Parameter(
                name="step_delay",
                value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE, double_value=float(seconds)
                ),
            )
        ]
    )
    res = session.call(SetParameters, "world_sim/set_parameters", req, timeout=10.0)
    if not res.results[0].successful:
        raise CommunicationError(f"world_sim refused step_delay {seconds}: {res.results[0].reason}")
    session.say(f"  world_sim step_delay = {seconds} s")


def _execute(
    session: Session,
    client: Any,
    phase: str,
    skill: str,
    feedback: bool = False,
    timeout: float = 60.0,
) -> dict[str, Any]:
    """Reset (seed EXEC_SEED), run ``skill`` through the ExecuteSkill action; the outcome as the
    client saw it."""
    from mep_msgs.msg import Reply
    from mep_msgs.srv import Reset

    session.call(Reset, names.WORLD_RESET, Reset.Request(seed=EXEC_SEED), timeout=10.0)

    def on_feedback(fb: Any) -> None:
        session.say(
            f"  {phase} execution feedback: {fb.steps_done}/{fb.budget} {fb.element or fb.action}"
        )

    t0 = time.monotonic()
    call = client.execute_async(skill, feedback_cb=on_feedback if feedback else None, timeout=10.0)
    row: dict[str, Any] = {"phase": phase, "skill": skill}
    try:
        r = call.result(timeout)
    except (
        CommunicationError
    ) as e:  # the server (or the link to it) never answered: say so, do not hang
        row.update(
            outcome="no result", message=str(e), steps=0, wall=round(time.monotonic() - t0, 2)
        )
        session.say(f"  {phase} execution of {skill}: no result within {timeout:.0f} s")
        return row
    row.update(
        outcome="result",
        code=int(r.reply.code),
        ok=r.reply.code == Reply.OK,
        success=bool(r.success),
        message=str(r.reply.message),
        steps=int(r.steps),
        seconds=round(float(r.seconds), 2),
        wall=round(time.monotonic() - t0, 2),
        feedbacks=call.feedbacks,
    )
    session.say(
        f"  {phase} execution of {skill}: code {row['code']}, {row['steps']} steps, server "
        f"{row['seconds']} s, client {row['wall']} s: {row['message']}"
    )
    return row


def slow_execution(delay: float) -> Hook:
    """``after_training``: a skill execution on a slow world (``step_delay`` = ``delay``), then the
    same at full speed.

    The skill: the first (in name order) that, at full speed from the reset of seed EXEC_SEED,
    reaches its effect in at least MIN_STEPS steps (seeds fixed: the same choice every run).
    Every execution is in ``results["executions"]`` (its steps count in the transitions check).
    """

    def hook(session: Session) -> None:
        from mep_ros.client import SkillClient

        client = SkillClient(session.node, server_timeout=10.0)
        rows: list[dict[str, Any]] = []
        session.results["executions"] = rows
        try:
            chosen = ""
            for skill in client.list_skills():
                rows.append(_execute(session, client, "probe", skill))
                if rows[-1].get("success") and rows[-1]["steps"] >= MIN_STEPS:
                    chosen = skill
                    break
            if not chosen:
                raise CommunicationError(
                    f"no skill reaches its effect in >= {MIN_STEPS} steps: nothing to slow down"
                )
            _step_delay(session, delay)
            rows.append(_execute(session, client, "slow", chosen, feedback=True))
            _step_delay(session, 0.0)
            rows.append(_execute(session, client, "after", chosen, feedback=True))
        finally:
            client.close()

    return hook


def main(argv: list[str]) -> int:
    """``drive.py OPTIONS_JSON`` (one robot) or ``drive.py --robots N OPTIONS_JSON`` (a fleet)."""
    robots = int(argv[1]) if argv[0] == "--robots" else 0
    slow = float(argv[1]) if argv[0] == "--slow-execution" else 0.0
    fields = json.loads(argv[-1])
    fields.setdefault("discovery", os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"))
    fields.setdefault("domain_id", int(os.environ["ROS_DOMAIN_ID"]))
    if robots:
        return Fleet(Options(**fields), robots, attach=True).run()
    return Session(
        Options(**fields),
        attach=True,
        after_training=slow_execution(slow) if slow else None,
        after_evaluation=counts,
    ).run()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
