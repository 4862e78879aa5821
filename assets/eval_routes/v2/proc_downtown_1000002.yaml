# Evaluation routes of proc_downtown_1000002 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes proc_downtown_1000002 --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: proc_downtown_1000002
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: 'r9:b1', s: 12.965}, goal: {lane: 'r14:f1', s: 49.646}, length_m: 323.572, density: regular, scenario: null, seed: 1000000}
  - {start: {lane: 'r15:f1', s: 32.1}, goal: {lane: 'r9:f1', s: 40.563}, length_m: 370.158, density: regular, scenario: null, seed: 1000003}
  - {start: {lane: 'r2:f0', s: 10.321}, goal: {lane: 'r14:b0', s: 65.839}, length_m: 393.741, density: regular, scenario: null, seed: 1000004}
  - {start: {lane: 'r20:b0', s: 21.965}, goal: {lane: 'r15:f0', s: 2.815}, length_m: 350.215, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: 'r2:b1', s: 42.627}, goal: {lane: 'r12:b1', s: 9.105}, length_m: 336.169, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: 'r18:f1', s: 44.223}, goal: {lane: 'r9:b1', s: 66.338}, length_m: 299.345, density: regular, scenario: null, seed: 1000008}
  - {start: {lane: 'r12:f1', s: 32.587}, goal: {lane: 'r14:b0', s: 67.12}, length_m: 376.42, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: 'r23:b1', s: 29.439}, goal: {lane: 'r16:f1', s: 16.002}, length_m: 248.105, density: regular, scenario: null, seed: 1000010}
  - {start: {lane: 'r7:f1', s: 21.496}, goal: {lane: 'r22:f0', s: 45.176}, length_m: 288.487, density: regular, scenario: null, seed: 1000013}
  - {start: {lane: 'r11:f0', s: 48.262}, goal: {lane: 'r10:b0', s: 33.773}, length_m: 330.636, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: 'r14:b1', s: 24.146}, goal: {lane: 'r16:f1', s: 11.677}, length_m: 328.978, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: 'r6:f0', s: 42.485}, goal: {lane: 'r2:b1', s: 52.158}, length_m: 251.113, density: regular, scenario: null, seed: 1000017}
  - {start: {lane: 'r4:b0', s: 16.503}, goal: {lane: 'r18:b1', s: 20.789}, length_m: 341.858, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: 'r8:f0', s: 21.372}, goal: {lane: 'r9:f1', s: 29.227}, length_m: 272.84, density: regular, scenario: null, seed: 1000020}
  - {start: {lane: 'r15:b1', s: 39.787}, goal: {lane: 'r0:b0', s: 23.376}, length_m: 321.425, density: regular, scenario: null, seed: 1000021}
  - {start: {lane: 'r7:f1', s: 18.49}, goal: {lane: 'r10:b0', s: 51.2}, length_m: 377.315, density: regular, scenario: null, seed: 1000022}
  - {start: {lane: 'r5:f0', s: 33.488}, goal: {lane: 'r14:b0', s: 51.329}, length_m: 269.631, density: regular, scenario: null, seed: 1000023}
  - {start: {lane: 'r7:b0', s: 39.031}, goal: {lane: 'r9:f0', s: 51.144}, length_m: 344.367, density: regular, scenario: null, seed: 1000024}
  - {start: {lane: 'r9:b1', s: 23.655}, goal: {lane: 'r8:b0', s: 39.444}, length_m: 288.732, density: regular, scenario: null, seed: 1000026}
  - {start: {lane: 'r11:f1', s: 48.73}, goal: {lane: 'r3:f0', s: 25.595}, length_m: 343.679, density: regular, scenario: null, seed: 1000027}
