version: 1
name: mining
description: 'Mining (Morere, Ott, Ramos, RA-L 2019; seed paper Table 1): gather materials and craft tools up to
  a necklace. Conditions are conjunctions.'
dag: true
features: [wood, stone, string, firewood, stick, arrow, bow, stone_pickaxe, coal, iron_ore, silver_ore, furnace_lit,
  iron, silver, iron_pickaxe, silverware, gold_ore, diamond, gold, earrings, goldware, necklace]
actions:
- name: get_wood
  effects: {wood: 1}
- name: get_stone
  effects: {stone: 1}
- name: get_string
  effects: {string: 1}
- name: make_firewood
  effects: {firewood: 1}
  condition: wood == 1
- name: make_stick
  effects: {stick: 1}
  condition: wood == 1
- name: make_arrow
  effects: {arrow: 1}
  condition: stone == 1 and string == 1
- name: make_bow
  effects: {bow: 1}
  condition: wood == 1 and string == 1
- name: make_stone_pickaxe
  effects: {stone_pickaxe: 1}
  condition: stone == 1 and stick == 1
- name: get_coal
  effects: {coal: 1}
  condition: stone_pickaxe == 1
- name: get_iron_ore
  effects: {iron_ore: 1}
  condition: stone_pickaxe == 1
- name: get_silver_ore
  effects: {silver_ore: 1}
  condition: stone_pickaxe == 1
- name: light_furnace
  effects: {furnace_lit: 1}
  condition: coal == 1
- name: smelt_iron
  effects: {iron: 1}
  condition: iron_ore == 1 and furnace_lit == 1
- name: smelt_silver
  effects: {silver: 1}
  condition: silver_ore == 1 and furnace_lit == 1
- name: make_iron_pickaxe
  effects: {iron_pickaxe: 1}
  condition: stick == 1 and iron == 1
- name: make_silverware
  effects: {silverware: 1}
  condition: silver == 1
- name: get_gold_ore
  effects: {gold_ore: 1}
  condition: iron_pickaxe == 1
- name: get_diamond
  effects: {diamond: 1}
  condition: iron_pickaxe == 1
- name: smelt_gold
  effects: {gold: 1}
  condition: furnace_lit == 1 and gold_ore == 1
- name: make_earrings
  effects: {earrings: 1}
  condition: silver == 1 and diamond == 1
- name: make_goldware
  effects: {goldware: 1}
  condition: gold == 1
- name: make_necklace
  effects: {necklace: 1}
  condition: diamond == 1 and gold == 1
noise: {model: single_flip, p: 0.05}
episode_length: 40
goal: {necklace: 1}
curriculum:
- {stick: 1}
- {stone_pickaxe: 1}
- {coal: 1}
- {furnace_lit: 1}
- {iron: 1}
- {iron_pickaxe: 1}
- {gold: 1}
- {necklace: 1}
