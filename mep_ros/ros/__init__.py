"""The ROS 2 layer between the nodes (:mod:`mep_ros.nodes`) and the core (:mod:`mep_ros.core`), by
concern.

- :mod:`.skill`: what the skill server does without ROS (``service``), its parameters, messages,
  autosave and feedback rate;
- :mod:`.world`: a world over ROS: the learner's port, what a world server publishes, the intake of
  others' steps and its rules, the world's messages (validated on the way in);
- :mod:`.robot`: a robot file checked against the installed interfaces and run on the bridge node;
- :mod:`.requests`: one long request at a time (the slot, without ROS; the runner on a node's
  worker);
- :mod:`.process`: how a node process runs: main loop, signals, ``ROS_DOMAIN_ID``, parameters,
  paths;
- :mod:`.recording`: what a recording missed of a world's steps (the recorder's bookkeeping).
"""
