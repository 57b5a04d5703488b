# The demo robot cell (examples/tabletop_robot.py) as an MEP world: put the cup on the shelf.
# The bridge reads the features from the robot's own topics and calls its own services and action;
# the robot's physics (when a grasp works, where a released cup lands) stays hidden in the robot.
version: 1
name: tabletop
description: a gripper on a sliding arm, a cup on the table and a shelf with a scale
features:
  - name: arm_at_cup
    topic: joint_states
    type: sensor_msgs/msg/JointState
    field: position[0]               # the arm_slide joint, metres
    predicate: between [0.9, 1.1]
  - name: holding
    topic: cup/in_gripper
    type: std_msgs/msg/Bool          # field defaults to 'data', predicate to 'truthy'
  - name: cup_on_shelf
    topic: shelf/weight
    type: std_msgs/msg/Float64
    predicate: "> 0.1"               # kg
    stale_after: 0.5
  - name: area_clear
    topic: safety/area_clear
    type: std_msgs/msg/Bool
actions:
  - name: grasp
    service: gripper/grip
    type: std_srvs/srv/SetBool
    request: {data: true}
    timeout: 2.0
    effects: {holding: 1}
    settle: 0.2
    success_field: success           # the gripper says when it closed on nothing
  - name: release
    service: gripper/grip
    type: std_srvs/srv/SetBool
    request: {data: false}
    timeout: 2.0
    effects: {holding: 0}
    settle: 0.2
  - name: move_to_cup
    action: arm/move
    type: test_msgs/action/Fibonacci
    goal: {order: 1}                 # pose 1: above the cup
    timeout: 3.0
    effects: {arm_at_cup: 1}
    settle: 0.2
    allowed: area_clear == 1         # never move the arm while a person is in the cell
  - name: move_to_shelf
    action: arm/move
    type: test_msgs/action/Fibonacci
    goal: {order: 2}                 # pose 2: above the shelf (where a reset parks the arm)
    timeout: 3.0
    effects: {arm_at_cup: 0}         # the arm leaves the cup for the shelf
    settle: 0.2
    allowed: area_clear == 1
reset:
  service: cell/reset
  type: std_srvs/srv/Trigger
  timeout: 2.0
  settle: 0.3
episode_length: 20
goal: {cup_on_shelf: 1}
# The learner: the paper's MEP ('mep'), which makes a skill for every effect it observes; the goal
# cup_on_shelf is no action's known effect (releasing over the shelf puts it there), so mep_plus,
# which keeps to known effects, has no skill for it. Measured (docs/robot.md, 50 in-process training
# runs on this cell's physics each): mep at 800 steps reached >= 9/10 in 49/50 runs (500 steps: 46/50,
# 300: 43/50); mep_plus with the goal declared by a 'place' action 39/50 at 800 and 36/50 until learned,
# with that place guarded by 'allowed: arm_at_cup == 0' 47/50 at 800 and 46/50 until learned (~440 steps).
# So this short chain keeps mep and its 800 steps (until_learned does nothing for mep).
training: {steps: 800, minutes: 1.5, episodes: 10, variant: mep}
start: [python, ../../examples/tabletop_robot.py]   # how `mep run --robot` starts this (demo) robot
