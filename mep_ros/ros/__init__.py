"""The ROS 2 layer between the nodes and the core: conversions, the world port over ROS, request guards, parameters."""
