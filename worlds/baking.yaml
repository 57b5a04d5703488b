version: 1
name: baking
description: 'Baking (Morere, Ott, Ramos, RA-L 2019; seed paper Table 1): cooking instructions. Each feature is
  named after the action that sets it. Conditions are conjunctions; follows the original code (no turn_oven_on ->
  cook_sultana_cookies edge).'
dag: true
features: [get_egg, break_egg, whisk_egg, pour_egg, get_flour, add_flour, get_sugar, pour_sugar, get_salt, add_salt,
  get_oil, pour_oil, get_milk, pour_milk, mix_liquids, mix_solids, mix_batter, get_butter, get_tray, oil_tray, get_chocolate,
  make_chocolate_chips, mix_in_chocolate_chips, pour_chocolate_batter, turn_oven_on, cook_chocolate_cookies, get_sultana,
  mix_in_sultana, pour_sultana_batter, cook_sultana_cookies]
actions:
- name: get_egg
  effects: {get_egg: 1}
- name: break_egg
  effects: {break_egg: 1}
  condition: get_egg == 1
- name: whisk_egg
  effects: {whisk_egg: 1}
  condition: break_egg == 1
- name: pour_egg
  effects: {pour_egg: 1}
  condition: whisk_egg == 1
- name: get_flour
  effects: {get_flour: 1}
- name: add_flour
  effects: {add_flour: 1}
  condition: get_flour == 1
- name: get_sugar
  effects: {get_sugar: 1}
- name: pour_sugar
  effects: {pour_sugar: 1}
  condition: get_sugar == 1
- name: get_salt
  effects: {get_salt: 1}
- name: add_salt
  effects: {add_salt: 1}
  condition: get_salt == 1
- name: get_oil
  effects: {get_oil: 1}
- name: pour_oil
  effects: {pour_oil: 1}
  condition: get_oil == 1
- name: get_milk
  effects: {get_milk: 1}
- name: pour_milk
  effects: {pour_milk: 1}
  condition: get_milk == 1
- name: mix_liquids
  effects: {mix_liquids: 1}
  condition: pour_egg == 1 and pour_oil == 1 and pour_milk == 1
- name: mix_solids
  effects: {mix_solids: 1}
  condition: add_flour == 1 and pour_sugar == 1 and add_salt == 1
- name: mix_batter
  effects: {mix_batter: 1}
  condition: mix_liquids == 1 and mix_solids == 1
- name: get_butter
  effects: {get_butter: 1}
- name: get_tray
  effects: {get_tray: 1}
- name: oil_tray
  effects: {oil_tray: 1}
  condition: get_butter == 1 and get_tray == 1
- name: get_chocolate
  effects: {get_chocolate: 1}
- name: make_chocolate_chips
  effects: {make_chocolate_chips: 1}
  condition: get_chocolate == 1
- name: mix_in_chocolate_chips
  effects: {mix_in_chocolate_chips: 1}
  condition: mix_batter == 1 and make_chocolate_chips == 1
- name: pour_chocolate_batter
  effects: {pour_chocolate_batter: 1}
  condition: oil_tray == 1 and mix_in_chocolate_chips == 1
- name: turn_oven_on
  effects: {turn_oven_on: 1}
- name: cook_chocolate_cookies
  effects: {cook_chocolate_cookies: 1}
  condition: pour_chocolate_batter == 1 and turn_oven_on == 1
- name: get_sultana
  effects: {get_sultana: 1}
- name: mix_in_sultana
  effects: {mix_in_sultana: 1}
  condition: mix_batter == 1 and get_sultana == 1
- name: pour_sultana_batter
  effects: {pour_sultana_batter: 1}
  condition: oil_tray == 1 and mix_in_sultana == 1
- name: cook_sultana_cookies
  effects: {cook_sultana_cookies: 1}
  condition: pour_sultana_batter == 1
noise: {model: single_flip, p: 0.05}
episode_length: 60
goal: {cook_sultana_cookies: 1}
