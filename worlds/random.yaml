version: 1
name: random
description: 'Random (Morere, Ott, Ramos, RA-L 2019; seed paper Table 1): the fixed published 100-node random graph.
  Each condition is an OR over the listed parents (any one suffices), as in the original code.'
dag: true
features: [f00, f01, f02, f03, f04, f05, f06, f07, f08, f09, f10, f11, f12, f13, f14, f15, f16, f17, f18, f19, f20,
  f21, f22, f23, f24, f25, f26, f27, f28, f29, f30, f31, f32, f33, f34, f35, f36, f37, f38, f39, f40, f41, f42,
  f43, f44, f45, f46, f47, f48, f49, f50, f51, f52, f53, f54, f55, f56, f57, f58, f59, f60, f61, f62, f63, f64,
  f65, f66, f67, f68, f69, f70, f71, f72, f73, f74, f75, f76, f77, f78, f79, f80, f81, f82, f83, f84, f85, f86,
  f87, f88, f89, f90, f91, f92, f93, f94, f95, f96, f97, f98, f99]
actions:
- name: a00
  effects: {f00: 1}
- name: a01
  effects: {f01: 1}
  condition: f00 == 1
- name: a02
  effects: {f02: 1}
  condition: f01 == 1 or f00 == 1
- name: a03
  effects: {f03: 1}
  condition: f02 == 1
- name: a04
  effects: {f04: 1}
  condition: f02 == 1 or f00 == 1 or f03 == 1
- name: a05
  effects: {f05: 1}
- name: a06
  effects: {f06: 1}
  condition: f03 == 1 or f02 == 1 or f01 == 1
- name: a07
  effects: {f07: 1}
  condition: f01 == 1 or f04 == 1 or f00 == 1 or f05 == 1 or f03 == 1 or f06 == 1 or f02 == 1
- name: a08
  effects: {f08: 1}
  condition: f00 == 1 or f04 == 1
- name: a09
  effects: {f09: 1}
  condition: f06 == 1
- name: a10
  effects: {f10: 1}
  condition: f05 == 1
- name: a11
  effects: {f11: 1}
- name: a12
  effects: {f12: 1}
  condition: f00 == 1 or f02 == 1
- name: a13
  effects: {f13: 1}
- name: a14
  effects: {f14: 1}
  condition: f13 == 1 or f02 == 1
- name: a15
  effects: {f15: 1}
  condition: f06 == 1
- name: a16
  effects: {f16: 1}
  condition: f02 == 1
- name: a17
  effects: {f17: 1}
  condition: f07 == 1
- name: a18
  effects: {f18: 1}
  condition: f12 == 1 or f03 == 1 or f11 == 1 or f01 == 1
- name: a19
  effects: {f19: 1}
- name: a20
  effects: {f20: 1}
  condition: f02 == 1 or f11 == 1
- name: a21
  effects: {f21: 1}
  condition: f12 == 1 or f00 == 1 or f18 == 1 or f02 == 1
- name: a22
  effects: {f22: 1}
  condition: f09 == 1 or f20 == 1 or f03 == 1
- name: a23
  effects: {f23: 1}
  condition: f13 == 1 or f22 == 1
- name: a24
  effects: {f24: 1}
  condition: f11 == 1
- name: a25
  effects: {f25: 1}
  condition: f09 == 1 or f19 == 1
- name: a26
  effects: {f26: 1}
  condition: f05 == 1
- name: a27
  effects: {f27: 1}
  condition: f02 == 1 or f04 == 1
- name: a28
  effects: {f28: 1}
- name: a29
  effects: {f29: 1}
  condition: f01 == 1
- name: a30
  effects: {f30: 1}
  condition: f08 == 1 or f22 == 1 or f10 == 1 or f19 == 1
- name: a31
  effects: {f31: 1}
- name: a32
  effects: {f32: 1}
  condition: f29 == 1 or f27 == 1 or f23 == 1 or f12 == 1
- name: a33
  effects: {f33: 1}
  condition: f00 == 1
- name: a34
  effects: {f34: 1}
- name: a35
  effects: {f35: 1}
  condition: f02 == 1 or f26 == 1 or f16 == 1
- name: a36
  effects: {f36: 1}
  condition: f33 == 1 or f11 == 1 or f23 == 1 or f06 == 1 or f07 == 1 or f14 == 1
- name: a37
  effects: {f37: 1}
  condition: f24 == 1 or f30 == 1 or f21 == 1 or f13 == 1
- name: a38
  effects: {f38: 1}
- name: a39
  effects: {f39: 1}
  condition: f27 == 1 or f16 == 1
- name: a40
  effects: {f40: 1}
  condition: f14 == 1 or f27 == 1 or f10 == 1
- name: a41
  effects: {f41: 1}
  condition: f04 == 1 or f37 == 1 or f23 == 1 or f32 == 1
- name: a42
  effects: {f42: 1}
  condition: f04 == 1 or f08 == 1
- name: a43
  effects: {f43: 1}
  condition: f30 == 1
- name: a44
  effects: {f44: 1}
  condition: f37 == 1
- name: a45
  effects: {f45: 1}
  condition: f12 == 1
- name: a46
  effects: {f46: 1}
  condition: f41 == 1 or f29 == 1
- name: a47
  effects: {f47: 1}
- name: a48
  effects: {f48: 1}
  condition: f08 == 1
- name: a49
  effects: {f49: 1}
  condition: f36 == 1 or f07 == 1 or f08 == 1 or f40 == 1
- name: a50
  effects: {f50: 1}
  condition: f28 == 1 or f43 == 1 or f24 == 1
- name: a51
  effects: {f51: 1}
  condition: f01 == 1 or f33 == 1
- name: a52
  effects: {f52: 1}
  condition: f06 == 1
- name: a53
  effects: {f53: 1}
  condition: f34 == 1 or f11 == 1
- name: a54
  effects: {f54: 1}
  condition: f11 == 1 or f03 == 1 or f26 == 1
- name: a55
  effects: {f55: 1}
  condition: f35 == 1 or f46 == 1
- name: a56
  effects: {f56: 1}
  condition: f47 == 1 or f21 == 1 or f05 == 1
- name: a57
  effects: {f57: 1}
  condition: f37 == 1 or f38 == 1 or f43 == 1 or f40 == 1
- name: a58
  effects: {f58: 1}
  condition: f06 == 1
- name: a59
  effects: {f59: 1}
  condition: f19 == 1 or f24 == 1
- name: a60
  effects: {f60: 1}
  condition: f44 == 1 or f26 == 1 or f09 == 1 or f45 == 1
- name: a61
  effects: {f61: 1}
- name: a62
  effects: {f62: 1}
  condition: f37 == 1
- name: a63
  effects: {f63: 1}
  condition: f55 == 1
- name: a64
  effects: {f64: 1}
  condition: f32 == 1
- name: a65
  effects: {f65: 1}
  condition: f48 == 1 or f52 == 1
- name: a66
  effects: {f66: 1}
- name: a67
  effects: {f67: 1}
- name: a68
  effects: {f68: 1}
  condition: f37 == 1 or f34 == 1
- name: a69
  effects: {f69: 1}
  condition: f24 == 1 or f52 == 1
- name: a70
  effects: {f70: 1}
  condition: f53 == 1 or f13 == 1
- name: a71
  effects: {f71: 1}
  condition: f49 == 1 or f52 == 1
- name: a72
  effects: {f72: 1}
  condition: f34 == 1
- name: a73
  effects: {f73: 1}
  condition: f14 == 1 or f57 == 1 or f67 == 1
- name: a74
  effects: {f74: 1}
  condition: f34 == 1
- name: a75
  effects: {f75: 1}
  condition: f72 == 1 or f50 == 1 or f54 == 1 or f52 == 1
- name: a76
  effects: {f76: 1}
  condition: f48 == 1
- name: a77
  effects: {f77: 1}
  condition: f00 == 1
- name: a78
  effects: {f78: 1}
- name: a79
  effects: {f79: 1}
  condition: f39 == 1 or f49 == 1 or f75 == 1 or f07 == 1
- name: a80
  effects: {f80: 1}
  condition: f30 == 1
- name: a81
  effects: {f81: 1}
  condition: f15 == 1 or f66 == 1 or f65 == 1
- name: a82
  effects: {f82: 1}
  condition: f28 == 1 or f33 == 1 or f03 == 1 or f16 == 1 or f77 == 1
- name: a83
  effects: {f83: 1}
  condition: f25 == 1 or f16 == 1 or f78 == 1 or f34 == 1
- name: a84
  effects: {f84: 1}
  condition: f78 == 1
- name: a85
  effects: {f85: 1}
- name: a86
  effects: {f86: 1}
  condition: f65 == 1
- name: a87
  effects: {f87: 1}
  condition: f04 == 1 or f79 == 1 or f77 == 1 or f66 == 1
- name: a88
  effects: {f88: 1}
  condition: f03 == 1
- name: a89
  effects: {f89: 1}
  condition: f22 == 1
- name: a90
  effects: {f90: 1}
  condition: f54 == 1 or f04 == 1 or f76 == 1
- name: a91
  effects: {f91: 1}
  condition: f32 == 1 or f49 == 1 or f48 == 1 or f09 == 1 or f47 == 1
- name: a92
  effects: {f92: 1}
  condition: f33 == 1
- name: a93
  effects: {f93: 1}
  condition: f14 == 1 or f39 == 1 or f44 == 1
- name: a94
  effects: {f94: 1}
  condition: f42 == 1 or f08 == 1
- name: a95
  effects: {f95: 1}
  condition: f73 == 1 or f11 == 1 or f00 == 1
- name: a96
  effects: {f96: 1}
  condition: f77 == 1
- name: a97
  effects: {f97: 1}
  condition: f85 == 1 or f32 == 1
- name: a98
  effects: {f98: 1}
  condition: f42 == 1
- name: a99
  effects: {f99: 1}
  condition: f91 == 1 or f93 == 1
noise: {model: single_flip, p: 0.05}
episode_length: 100
goal: {f99: 1}
