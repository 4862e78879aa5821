# Evaluation routes of carla_town01 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes carla_town01 --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: carla_town01
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: '3.0:1', s: 10.223}, goal: {lane: '21.0:1', s: 31.164}, length_m: 280.772, density: regular, scenario: null, seed: 1000004}
  - {start: {lane: '4.0:-1', s: 151.267}, goal: {lane: '25.0:1', s: 5.213}, length_m: 347.53, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: '10.0:-1', s: 84.509}, goal: {lane: '12.0:1', s: 166.106}, length_m: 388.458, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: '1.0:1', s: 97.453}, goal: {lane: '12.0:1', s: 131.379}, length_m: 397.547, density: regular, scenario: null, seed: 1000011}
  - {start: {lane: '12.0:1', s: 103.909}, goal: {lane: '1.0:1', s: 7.811}, length_m: 394.54, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: '12.0:1', s: 80.651}, goal: {lane: '2.0:1', s: 7.218}, length_m: 358.034, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: '8.0:1', s: 241.627}, goal: {lane: '4.0:1', s: 35.361}, length_m: 363.527, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: '10.0:1', s: 32.757}, goal: {lane: '4.0:-1', s: 33.654}, length_m: 319.459, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: '21.0:-1', s: 16.336}, goal: {lane: '2.0:-1', s: 35.331}, length_m: 198.585, density: regular, scenario: null, seed: 1000034}
  - {start: {lane: '1.0:1', s: 148.594}, goal: {lane: '7.0:-1', s: 15.595}, length_m: 368.231, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: '12.0:1', s: 84.077}, goal: {lane: '9.0:-1', s: 12.602}, length_m: 301.626, density: regular, scenario: null, seed: 1000044}
  - {start: {lane: '1.0:1', s: 101.29}, goal: {lane: '12.0:1', s: 111.524}, length_m: 373.855, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: '25.0:1', s: 9.551}, goal: {lane: '12.0:-1', s: 14.732}, length_m: 325.009, density: regular, scenario: null, seed: 1000051}
  - {start: {lane: '12.0:-1', s: 191.325}, goal: {lane: '10.0:1', s: 105.699}, length_m: 299.766, density: regular, scenario: null, seed: 1000057}
  - {start: {lane: '25.0:1', s: 13.966}, goal: {lane: '12.0:-1', s: 6.911}, length_m: 312.773, density: regular, scenario: null, seed: 1000058}
  - {start: {lane: '4.0:1', s: 139.181}, goal: {lane: '15.0:-1', s: 46.519}, length_m: 366.864, density: regular, scenario: null, seed: 1000059}
  - {start: {lane: '12.0:1', s: 167.767}, goal: {lane: '9.0:-1', s: 6.964}, length_m: 212.298, density: regular, scenario: null, seed: 1000061}
  - {start: {lane: '4.0:-1', s: 197.462}, goal: {lane: '8.0:1', s: 2.691}, length_m: 225.555, density: regular, scenario: null, seed: 1000062}
  - {start: {lane: '10.0:1', s: 102.318}, goal: {lane: '12.0:-1', s: 72.555}, length_m: 354.946, density: regular, scenario: null, seed: 1000067}
  - {start: {lane: '12.0:1', s: 102.736}, goal: {lane: '10.0:-1', s: 59.147}, length_m: 395.292, density: regular, scenario: null, seed: 1000070}
