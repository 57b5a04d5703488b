"""What the skill server publishes, and its actions' feedback and cancel: the ROS side of a skill
service.

:class:`SkillTopics` is the service's :class:`~mep_ros.ros.skill.collaborators.Outputs` over the
topics ``skill_server/{events,library,feedback,result}`` (the library latched); :class:`GoalChannel`
is one action goal's step feedback, training progress and cancel, handed to the service for that
request.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from mep_msgs.action import Train as TrainAction
from mep_msgs.msg import Feedback, LibrarySnapshot, SkillEvent, SkillResult
from mep_msgs_py import names
from mep_msgs_py.qos import EVENTS, LATCHED
from mep_ros.ros.requests.slot import RequestSlot

from . import messages


class SkillTopics:
    """The skill server's topics on ``node``; ``source`` names it in its feedback messages."""

    def __init__(self, node: Any, source: str) -> None:
        self.source = source
        self.events = node.create_publisher(SkillEvent, names.SKILL_SERVER_EVENTS, EVENTS)
        self.snapshots = node.create_publisher(LibrarySnapshot, names.SKILL_SERVER_LIBRARY, LATCHED)
        self.progress = node.create_publisher(Feedback, names.SKILL_SERVER_FEEDBACK, EVENTS)
        self.results = node.create_publisher(SkillResult, names.SKILL_SERVER_RESULT, EVENTS)

    def event(self, ev: Mapping[str, Any], features: Sequence[str]) -> None:
        self.events.publish(messages.event_msg(ev, features))

    def library(self, snapshot: Mapping[str, Any], observations: int) -> None:
        self.snapshots.publish(messages.snapshot_msg(snapshot, observations))

    def feedback(self, kind: str, done: int, total: int, message: str) -> None:
        self.progress.publish(messages.feedback_msg(self.source, kind, done, total, message))

    def result(self, msg: SkillResult) -> None:
        """The result of an execution (the bag holds every one, also the action's)."""
        self.results.publish(msg)


class GoalChannel:
    """One action goal of the skill server: its cancel (the goal's or the slot's) and its feedback.

    ``n_features``: the world's, for the state in an execution's step feedback.
    """

    def __init__(self, goal_handle: Any, slot: RequestSlot, n_features: int = 0) -> None:
        self.goal_handle, self.slot, self.n_features = goal_handle, slot, n_features

    def cancelled(self) -> bool:
        """skill_server/cancel, or a cancel of this goal."""
        return self.slot.cancel_event.is_set() or self.goal_handle.is_cancel_requested

    def step(self, feedback: Any) -> None:
        """An execution's step feedback (a :class:`~mep_ros.ros.skill.values.StepFeedback`)."""
        self.goal_handle.publish_feedback(messages.step_feedback_msg(feedback, self.n_features))


def arm_count(agent: Any) -> int:
    """Arms of every skill of ``agent`` now."""
    return sum(len(s.arms) for s in agent.skills.values())


class TrainProgress:
    """A training goal's progress feedback: steps done of the total, the skills and arms ``agent``
    has."""

    def __init__(self, goal_handle: Any, agent: Any) -> None:
        self.goal_handle, self.agent = goal_handle, agent

    def __call__(self, done: int, total: int) -> None:
        self.goal_handle.publish_feedback(
            TrainAction.Feedback(
                done=done,
                total=total,
                arms=arm_count(self.agent),
                skills=len(self.agent.skill_names()),
            )
        )
