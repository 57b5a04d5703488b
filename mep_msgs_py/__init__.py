"""mep_msgs_py: the mep message schemas (JSON in std_msgs/String), ROS names and QoS profiles.

``mep_msgs_py.messages`` and ``mep_msgs_py.names`` import no ROS; ``mep_msgs_py.ros`` (String
conversion) and ``mep_msgs_py.qos`` (QoS profiles) need rclpy.
"""

from .messages import (REGISTRY, SCHEMA_VERSION, Feedback, GoalResult, LibrarySnapshot, Message, Proposal,
                       Reply, SkillEvent, SkillList, SkillResult, State, TrainReport, Transition,
                       WorldDescription, decode, decode_dict, encode)

__all__ = [
    "REGISTRY", "SCHEMA_VERSION", "Feedback", "GoalResult", "LibrarySnapshot", "Message", "Proposal", "Reply",
    "SkillEvent", "SkillList", "SkillResult", "State", "TrainReport", "Transition", "WorldDescription",
    "decode", "decode_dict", "encode",
]
