"""The recorder's bookkeeping without ROS: :mod:`.gaps` (which of a world's steps a recording missed
and what to fetch from ``world/history``); the node is :mod:`mep_ros.nodes.recorder`, the bag
:mod:`mep_ros.bag`."""
