"""The algorithm in pure Python (never rclpy): worlds, the learner, baselines, planning.

Where to look:

- worlds: :mod:`.world` (the engine), :mod:`.conditions` (the condition grammar), :mod:`.world_file`
  (YAML files), :mod:`.generator` (seeded random and deep worlds), :mod:`.pddl_worlds` (PDDL
  problems as worlds), :mod:`.stats` (Table 1), :mod:`.oracle` (shortest true plans);
- what a learner sees of a world: :mod:`.port` (``WorldInterface``, ``WorldPort``, ``LocalPort``);
- the learner: :mod:`.learner` (``MepAgent``, its config, training, libraries); :mod:`.model_plan`
  (goals planned over the learned model), :mod:`.goal_loop` (the goal loop the learner and the goal
  executor share), :mod:`.model_compare` (learned against true conditions);
- the experiment table's methods: :mod:`.methods` (the registry), :mod:`.baselines`, :mod:`.stacks`
  (the learned model as PDDL and BehaviorTree.CPP);
- robots: :mod:`.robot_file`, :mod:`.robot_spec`, :mod:`.robot_state`;
- shared: :mod:`.errors`, :mod:`.params` (checked settings), :mod:`.safe_files` (race-free files,
  the one atomic write), :mod:`.strict_yaml`, :mod:`.file_checks`, :mod:`.seeds`, :mod:`.naming`.
"""
