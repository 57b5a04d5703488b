"""The ROS 2 nodes, one thin module per executable.

A node process exits 0 on SIGINT/SIGTERM from its first line, and exits 1 with one line when a
Python module it needs is missing (:mod:`mep_ros.ros.process.requirements`), before it imports or
serves anything.
"""

from mep_ros.ros.process import requirements as _requirements
from mep_ros.ros.process import signals as _signals

#: the executables (``ros2 run mep_ros <name>``), one module each
NODES = ("world_sim", "skill_server", "goal_executor", "recorder", "robot_bridge")

_started = _signals.node_process(tuple(f"mep_ros.nodes.{n}" for n in NODES))
if _started:
    _signals.while_importing()  # rclpy and the message packages take a second or more to import
    _requirements.check(_started)
