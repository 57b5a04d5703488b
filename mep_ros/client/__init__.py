"""Blocking, timeout-bounded clients for the mep services, usable from any rclpy node or script.

One module per concern: :mod:`.qos` (``SERVICE_QOS``, :func:`action_client`), :mod:`.goal`
(:class:`Goal`, an action goal resent with the same id when its response was lost), :mod:`.caller`
(:class:`ServiceCaller`, the thread-shared service caller), :mod:`.skills` (:class:`SkillClient` and
:class:`SkillCall`, the facade over the skill server, and :func:`train_request`),
:mod:`.behavior_tree` (BehaviorTree.CPP skill nodes over the ``ExecuteSkill`` action; extra
``stacks``, not imported here).

Example::

    rclpy.init()
    node = rclpy.create_node("my_task", namespace="/mep")
    skills = SkillClient(node)
    print(skills.list_skills())
    result = skills.execute("necklace_to_1", timeout=30.0,
                            feedback_cb=lambda fb: print(fb.steps_done, fb.action))
    print(result.success, result.steps, result.arm, result.reply.message)

A refusal is a typed result with ``success == False``, not an exception (see :mod:`.skills`).
"""

from .caller import ServiceCaller
from .goal import GOAL_RESEND, Goal, GoalResult
from .qos import SERVICE_QOS, action_client
from .skills import FEEDBACK_GRACE, SkillCall, SkillClient, train_request

__all__ = [
    "FEEDBACK_GRACE",
    "GOAL_RESEND",
    "GoalResult",
    "SERVICE_QOS",
    "Goal",
    "ServiceCaller",
    "SkillCall",
    "SkillClient",
    "action_client",
    "train_request",
]
