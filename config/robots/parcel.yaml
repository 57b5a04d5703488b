# The second demo cell (examples/parcel_robot.py) as an MEP world: get the waiting parcel into the cart.
# A 7-step chain (close the door, release, advance, read the label, divert, dock the cart, push); the
# robot's physics (when the belt runs, when the diverter and the pusher obey) stays hidden in the robot.
version: 1
name: parcel
description: a parcel line behind a door, with a belt, a label scanner, a diverter and a cart
features:
  - name: door_closed
    topic: door/closed
    type: std_msgs/msg/Bool
  - name: parcel_on_belt
    topic: belt/load
    type: std_msgs/msg/Float64
    predicate: "> 0.5"               # kg
  - name: parcel_at_scanner
    topic: scanner/beam
    type: std_msgs/msg/Bool          # the light barrier (flickers)
  - name: label_read
    topic: scanner/code
    type: std_msgs/msg/Int32
    predicate: "> 0"                 # 0: no label read
  - name: diverter_to_cart
    topic: joint_states
    type: sensor_msgs/msg/JointState
    field: position[0]               # the diverter joint, rad (0 reject chute, 0.8 cart chute)
    predicate: "> 0.6"
  - name: cart_docked
    topic: joint_states
    type: sensor_msgs/msg/JointState
    field: position[1]               # the cart rail, m (0 parked, 2 docked)
    predicate: between [1.9, 2.1]
  - name: parcel_in_cart
    topic: cart/weight
    type: std_msgs/msg/Float64
    predicate: "> 0.5"
actions:
  - name: close_door
    service: door/set
    type: std_srvs/srv/SetBool
    request: {data: true}
    effects: {door_closed: 1}
    settle: 0.2
  - name: open_door
    service: door/set
    type: std_srvs/srv/SetBool
    request: {data: false}
    effects: {door_closed: 0}
    settle: 0.2
  - name: release_parcel
    service: infeed/release
    type: std_srvs/srv/Trigger
    effects: {parcel_on_belt: 1}
    settle: 0.2
    success_field: success           # false when no parcel is waiting
  - name: advance_belt
    action: belt/advance
    type: test_msgs/action/Fibonacci
    goal: {order: 1}
    timeout: 3.0
    effects: {parcel_at_scanner: 1}
    settle: 0.2
  - name: read_label
    service: scanner/read
    type: std_srvs/srv/Trigger
    effects: {label_read: 1}
    settle: 0.2
    success_field: success
  - name: divert_to_cart
    service: diverter/set
    type: std_srvs/srv/SetBool
    request: {data: true}
    effects: {diverter_to_cart: 1}
    settle: 0.2
    success_field: success
  - name: divert_to_reject
    service: diverter/set
    type: std_srvs/srv/SetBool
    request: {data: false}
    effects: {diverter_to_cart: 0}
    settle: 0.2
  - name: dock_cart
    action: cart/move
    type: test_msgs/action/Fibonacci
    goal: {order: 1}
    timeout: 3.0
    effects: {cart_docked: 1}
    settle: 0.2
    allowed: door_closed == 1        # never drive the cart while the door is open
  - name: park_cart
    action: cart/move
    type: test_msgs/action/Fibonacci
    goal: {order: 0}
    timeout: 3.0
    effects: {cart_docked: 0}
    settle: 0.2
    allowed: door_closed == 1
  - name: push_parcel
    service: pusher/push
    type: std_srvs/srv/Trigger
    effects: {parcel_in_cart: 1, parcel_on_belt: 0, parcel_at_scanner: 0}
    settle: 0.2
    success_field: success
reset:
  service: cell/reset
  type: std_srvs/srv/Trigger
  timeout: 2.0
  settle: 0.3
episode_length: 30
goal: {parcel_in_cart: 1}
# The learner: mep_plus (the default), trained until learned with 800 steps as the cap (docs/robot.md, measured in
# process over 50 training runs on this cell's physics: 48/50 reached >= 9/10, median 630 steps, 1.01x the oracle's
# steps). The paper's mep fails this 7-step chain: 0/50 runs >= 9/10 at 800 steps, 2/50 at 3,000.
training: {steps: 800, until_learned: true, minutes: 3.0, episodes: 10, variant: mep_plus}
start: [python, ../../examples/parcel_robot.py]   # how `mep run --robot` starts this (demo) robot
