"""ROS names of the mep system: topics, services and actions, all relative so ``-r __ns:=/robot1``
moves them.

One service per verb, with the action or skill name in the request: the number of endpoints does
not grow with the number of actions and skills (see docs/ros.md, "Scaling").
"""

from __future__ import annotations

#: Default namespace the orchestrator and the docs use.
DEFAULT_NAMESPACE = "/mep"

# world_sim and robot_bridge (the world interface)
WORLD_STATE = "world/state"  #: mep_msgs/msg/State, latched
WORLD_TRANSITIONS = "world/transitions"  #: mep_msgs/msg/Transition, lossless
WORLD_DESCRIPTION = "world/description"  #: mep_msgs/msg/WorldDescription, latched
WORLD_ACT = "world/act"  #: mep_msgs/srv/Act
WORLD_RESET = "world/reset"  #: mep_msgs/srv/Reset
WORLD_DESCRIBE = "world/describe"  #: mep_msgs/srv/Describe
WORLD_OBSERVE = "world/observe"  #: mep_msgs/srv/Observe
WORLD_HISTORY = "world/history"  #: mep_msgs/srv/History

# skill_server
SKILL_SERVER_EXECUTE = "skill_server/execute"  #: mep_msgs/srv/Execute
SKILL_SERVER_EXECUTE_SKILL = "skill_server/execute_skill"  #: mep_msgs/action/ExecuteSkill
SKILL_SERVER_PROPOSE = "skill_server/propose"  #: mep_msgs/srv/Propose
SKILL_SERVER_TRAIN = "skill_server/train"  #: mep_msgs/srv/Train
SKILL_SERVER_TRAIN_SKILLS = "skill_server/train_skills"  #: mep_msgs/action/Train
SKILL_SERVER_LIST = "skill_server/list"  #: mep_msgs/srv/ListSkills
SKILL_SERVER_SAVE = "skill_server/save"  #: mep_msgs/srv/SaveLibrary
SKILL_SERVER_LOAD = "skill_server/load"  #: mep_msgs/srv/LoadLibrary
SKILL_SERVER_CANCEL = "skill_server/cancel"  #: mep_msgs/srv/Cancel
SKILL_SERVER_EXPORT_PDDL = "skill_server/export_pddl"  #: mep_msgs/srv/ExportPddl
SKILL_SERVER_EVENTS = "skill_server/events"  #: mep_msgs/msg/SkillEvent
SKILL_SERVER_LIBRARY = "skill_server/library"  #: mep_msgs/msg/LibrarySnapshot, latched
SKILL_SERVER_FEEDBACK = "skill_server/feedback"  #: mep_msgs/msg/Feedback
SKILL_SERVER_RESULT = "skill_server/result"  #: mep_msgs/msg/SkillResult of every execution

# goal_executor
GOAL_EXECUTOR_RUN = "goal_executor/run"  #: mep_msgs/srv/Run
GOAL_EXECUTOR_RUN_GOAL = "goal_executor/run_goal"  #: mep_msgs/action/RunGoal
GOAL_EXECUTOR_CANCEL = "goal_executor/cancel"  #: mep_msgs/srv/Cancel
GOAL_EXECUTOR_FEEDBACK = "goal_executor/feedback"  #: mep_msgs/msg/Feedback
GOAL_EXECUTOR_RESULT = "goal_executor/result"  #: mep_msgs/msg/GoalResult

#: suffix of the service-introspection event topic of every service
SERVICE_EVENT_SUFFIX = "/_service_event"


def service_event(service: str) -> str:
    """The introspection event topic of ``service``."""
    return service.rstrip("/") + SERVICE_EVENT_SUFFIX
