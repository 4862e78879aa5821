# Evaluation routes of proc_grid_1000000 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes proc_grid_1000000 --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: proc_grid_1000000
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: 'r8:f0', s: 13.459}, goal: {lane: 'r3:b0', s: 54.57}, length_m: 345.455, density: regular, scenario: null, seed: 1000000}
  - {start: {lane: 'r6:b1', s: 68.868}, goal: {lane: 'r8:b0', s: 16.604}, length_m: 242.188, density: regular, scenario: null, seed: 1000001}
  - {start: {lane: 'r11:b0', s: 28.831}, goal: {lane: 'r4:f0', s: 39.121}, length_m: 298.758, density: regular, scenario: null, seed: 1000003}
  - {start: {lane: 'r2:f0', s: 12.22}, goal: {lane: 'r1:b0', s: 68.948}, length_m: 346.76, density: regular, scenario: null, seed: 1000004}
  - {start: {lane: 'r16:b0', s: 17.652}, goal: {lane: 'r4:f0', s: 2.387}, length_m: 361.961, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: 'r3:f0', s: 50.304}, goal: {lane: 'r9:f0', s: 8.259}, length_m: 350.08, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: 'r9:b0', s: 41.241}, goal: {lane: 'r8:b1', s: 64.975}, length_m: 395.527, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: 'r0:b0', s: 76.62}, goal: {lane: 'r4:b1', s: 64.548}, length_m: 398.803, density: regular, scenario: null, seed: 1000011}
  - {start: {lane: 'r6:f1', s: 24.262}, goal: {lane: 'r1:b0', s: 46.282}, length_m: 300.743, density: regular, scenario: null, seed: 1000013}
  - {start: {lane: 'r8:b0', s: 51.367}, goal: {lane: 'r10:f1', s: 40.532}, length_m: 359.387, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: 'r11:f0', s: 18.53}, goal: {lane: 'r4:b0', s: 11.143}, length_m: 332.309, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: 'r4:f0', s: 16.009}, goal: {lane: 'r3:b0', s: 25.388}, length_m: 306.186, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: 'r12:f0', s: 60.046}, goal: {lane: 'r0:b0', s: 40.049}, length_m: 298.844, density: regular, scenario: null, seed: 1000021}
  - {start: {lane: 'r6:f1', s: 20.868}, goal: {lane: 'r10:b0', s: 58.581}, length_m: 381.881, density: regular, scenario: null, seed: 1000022}
  - {start: {lane: 'r6:f1', s: 44.052}, goal: {lane: 'r9:f0', s: 59.249}, length_m: 312.592, density: regular, scenario: null, seed: 1000024}
  - {start: {lane: 'r10:f1', s: 16.075}, goal: {lane: 'r12:b0', s: 26.815}, length_m: 309.859, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: 'r18:f0', s: 69.044}, goal: {lane: 'r19:b0', s: 45.009}, length_m: 353.904, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: 'r8:f0', s: 6.182}, goal: {lane: 'r17:f1', s: 46.498}, length_m: 352.523, density: regular, scenario: null, seed: 1000032}
  - {start: {lane: 'r4:b1', s: 16.683}, goal: {lane: 'r17:f1', s: 19.605}, length_m: 399.551, density: regular, scenario: null, seed: 1000033}
  - {start: {lane: 'r9:b0', s: 49.124}, goal: {lane: 'r6:f0', s: 57.575}, length_m: 386.0, density: regular, scenario: null, seed: 1000035}
