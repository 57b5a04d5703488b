"""The learned model in the task stacks robots run: PDDL for planners (PlanSys2) and
BehaviorTree.CPP trees.

- :mod:`.pddl`: the learned model (known effects, learned preconditions) as PDDL domain and problem
  text.
- :mod:`.planning`: plans over that model with Fast Downward through unified-planning (the
  ``stacks`` extra).
- :mod:`.bt`: a goal as a BehaviorTree.CPP v4 tree of skill nodes, and the Groot2 palette of the
  learned skills.
- :mod:`.method`: ``mep_plus_fd``, the experiment-table method that trains, plans and re-plans.

Pure Python: nothing here imports ROS. See ``docs/stacks.md``.
"""
