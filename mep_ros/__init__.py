"""mep_ros: a robot learns skills from its own actions (MEP) and serves them over ROS 2.

Where to look: :mod:`mep_ros.core` is the algorithm in pure Python (worlds, learner, baselines,
planning over the learned model; never rclpy); :mod:`mep_ros.nodes` are the ROS 2 nodes, thin over
:mod:`mep_ros.ros` (the layer between nodes and core); :mod:`mep_ros.client` are clients for any
rclpy code; :mod:`mep_ros.orchestrator` starts and drives a run; :mod:`mep_ros.cli` is the ``mep``
command; :mod:`mep_ros.experiment` the paper's tables; :mod:`mep_ros.bag` and :mod:`mep_ros.report`
what a run leaves. README.md has the map.
"""
