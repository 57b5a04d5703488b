# The parcel cell (examples/parcel_robot.py, config/robots/parcel.yaml) as an in-process world: the robot's hidden
# physics written as conditions, the robot file's safety guards as conditions too (a refused step changes nothing).
# Not modelled: the robot's 15 % failed label reads and 5 % failed motions (here: single-flip noise).
version: 1
name: parcel
description: the parcel demo cell's physics (examples/parcel_robot.py) as conditions
features: [door_closed, parcel_on_belt, parcel_at_scanner, label_read, diverter_to_cart, cart_docked, parcel_in_cart]
actions:
- name: close_door
  effects: {door_closed: 1}
- name: open_door
  effects: {door_closed: 0}
- name: release_parcel
  effects: {parcel_on_belt: 1}
  condition: parcel_on_belt == 0 and parcel_in_cart == 0     # the infeed's one parcel is still waiting
- name: advance_belt
  effects: {parcel_at_scanner: 1}
  condition: door_closed == 1 and parcel_on_belt == 1
- name: read_label
  effects: {label_read: 1}
  condition: parcel_at_scanner == 1
- name: divert_to_cart
  effects: {diverter_to_cart: 1}
  condition: label_read == 1
- name: divert_to_reject
  effects: {diverter_to_cart: 0}
- name: dock_cart
  effects: {cart_docked: 1}
  condition: door_closed == 1                                # the robot file's guard
- name: park_cart
  effects: {cart_docked: 0}
  condition: door_closed == 1
- name: push_parcel
  effects: {parcel_in_cart: 1, parcel_on_belt: 0, parcel_at_scanner: 0}
  condition: parcel_at_scanner == 1 and diverter_to_cart == 1 and cart_docked == 1
noise: {model: single_flip, p: 0.02}
episode_length: 30
goal: {parcel_in_cart: 1}
