# Evaluation routes of proc_suburb_1000001 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes proc_suburb_1000001 --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: proc_suburb_1000001
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: 'r15:b0', s: 41.037}, goal: {lane: 'r17:b0', s: 3.658}, length_m: 327.084, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: 'r1:b0', s: 129.896}, goal: {lane: 'r8:b0', s: 9.878}, length_m: 338.95, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: 'r0:b0', s: 94.289}, goal: {lane: 'r14:f0', s: 111.449}, length_m: 395.781, density: regular, scenario: null, seed: 1000011}
  - {start: {lane: 'r7:b0', s: 82.677}, goal: {lane: 'r0:b0', s: 68.545}, length_m: 331.526, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: 'r11:f0', s: 36.371}, goal: {lane: 'r15:f0', s: 8.377}, length_m: 394.085, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: 'r11:f0', s: 28.23}, goal: {lane: 'r8:b0', s: 13.86}, length_m: 329.576, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: 'r7:b0', s: 83.479}, goal: {lane: 'r6:b0', s: 36.748}, length_m: 362.052, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: 'r17:f0', s: 70.657}, goal: {lane: 'r16:f0', s: 63.623}, length_m: 341.91, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: 'r3:f0', s: 27.728}, goal: {lane: 'r2:f0', s: 49.21}, length_m: 398.836, density: regular, scenario: null, seed: 1000033}
  - {start: {lane: 'r0:b0', s: 143.769}, goal: {lane: 'r15:f0', s: 16.841}, length_m: 378.56, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: 'r0:b0', s: 98.001}, goal: {lane: 'r14:f0', s: 92.002}, length_m: 372.622, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: 'r13:b0', s: 64.432}, goal: {lane: 'r0:f0', s: 5.39}, length_m: 269.227, density: regular, scenario: null, seed: 1000054}
  - {start: {lane: 'r10:f0', s: 71.977}, goal: {lane: 'r9:b0', s: 67.959}, length_m: 330.462, density: regular, scenario: null, seed: 1000057}
  - {start: {lane: 'r18:b0', s: 46.848}, goal: {lane: 'r10:b0', s: 6.198}, length_m: 323.302, density: regular, scenario: null, seed: 1000058}
  - {start: {lane: 'r9:f0', s: 63.961}, goal: {lane: 'r10:b0', s: 54.603}, length_m: 321.169, density: regular, scenario: null, seed: 1000067}
  - {start: {lane: 'r11:f0', s: 35.961}, goal: {lane: 'r1:b0', s: 83.458}, length_m: 393.323, density: regular, scenario: null, seed: 1000070}
  - {start: {lane: 'r1:f0', s: 100.902}, goal: {lane: 'r8:b0', s: 7.131}, length_m: 350.582, density: regular, scenario: null, seed: 1000071}
  - {start: {lane: 'r13:b0', s: 16.63}, goal: {lane: 'r7:f0', s: 75.145}, length_m: 391.613, density: regular, scenario: null, seed: 1000075}
  - {start: {lane: 'r16:f0', s: 57.527}, goal: {lane: 'r13:f0', s: 91.808}, length_m: 391.413, density: regular, scenario: null, seed: 1000077}
  - {start: {lane: 'r15:b0', s: 90.738}, goal: {lane: 'r12:b0', s: 13.031}, length_m: 383.459, density: regular, scenario: null, seed: 1000079}
