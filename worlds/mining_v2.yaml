version: 1
name: mining_v2
description: 'MiningV2: OUR RECONSTRUCTION (the seed paper never published it). Mining plus consuming effects: a
  successful crafting or smelting action sets the materials it uses back to 0; tools and furnace_lit are never consumed.'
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
  effects: {firewood: 1, wood: 0}
  condition: wood == 1
- name: make_stick
  effects: {stick: 1, wood: 0}
  condition: wood == 1
- name: make_arrow
  effects: {arrow: 1, stone: 0, string: 0}
  condition: stone == 1 and string == 1
- name: make_bow
  effects: {bow: 1, wood: 0, string: 0}
  condition: wood == 1 and string == 1
- name: make_stone_pickaxe
  effects: {stone_pickaxe: 1, stone: 0, stick: 0}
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
  effects: {furnace_lit: 1, coal: 0}
  condition: coal == 1
- name: smelt_iron
  effects: {iron: 1, iron_ore: 0}
  condition: iron_ore == 1 and furnace_lit == 1
- name: smelt_silver
  effects: {silver: 1, silver_ore: 0}
  condition: silver_ore == 1 and furnace_lit == 1
- name: make_iron_pickaxe
  effects: {iron_pickaxe: 1, stick: 0, iron: 0}
  condition: stick == 1 and iron == 1
- name: make_silverware
  effects: {silverware: 1, silver: 0}
  condition: silver == 1
- name: get_gold_ore
  effects: {gold_ore: 1}
  condition: iron_pickaxe == 1
- name: get_diamond
  effects: {diamond: 1}
  condition: iron_pickaxe == 1
- name: smelt_gold
  effects: {gold: 1, gold_ore: 0}
  condition: furnace_lit == 1 and gold_ore == 1
- name: make_earrings
  effects: {earrings: 1, silver: 0, diamond: 0}
  condition: silver == 1 and diamond == 1
- name: make_goldware
  effects: {goldware: 1, gold: 0}
  condition: gold == 1
- name: make_necklace
  effects: {necklace: 1, diamond: 0, gold: 0}
  condition: diamond == 1 and gold == 1
noise: {model: single_flip, p: 0.05}
episode_length: 80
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
