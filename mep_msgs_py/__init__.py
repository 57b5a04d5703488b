"""mep_msgs_py: the Python face of the typed mep_msgs interfaces: ROS names, QoS and value
conversions.

``mep_msgs_py.names`` (topic, service and action names) and ``mep_msgs_py.values`` (bitsets,
goals, stamps to and from message fields) import no rclpy; ``mep_msgs_py.qos`` (QoS profiles)
does. Nothing here imports ``mep_ros``.
"""
