"""The ROS 2 nodes, one thin module per executable; a node process exits 0 on SIGINT/SIGTERM from its first line."""

from mep_ros.ros.process import signals as _signals

#: the executables (``ros2 run mep_ros <name>``), one module each
NODES = ("world_sim", "skill_server", "goal_executor", "recorder", "robot_bridge")

if _signals.node_process(tuple(f"mep_ros.nodes.{n}" for n in NODES)):
    _signals.while_importing()  # rclpy and the message packages take a second or more to import
