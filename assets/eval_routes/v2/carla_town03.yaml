# Evaluation routes of carla_town03 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes carla_town03 --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: carla_town03
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: '29.0:-2', s: 63.31}, goal: {lane: '80.0:1', s: 6.911}, length_m: 180.633, density: regular, scenario: null, seed: 1000002}
  - {start: {lane: '69.0:-2', s: 132.774}, goal: {lane: '83.0:1', s: 92.539}, length_m: 334.8, density: regular, scenario: null, seed: 1000003}
  - {start: {lane: '3.0:3', s: 77.483}, goal: {lane: '20.0:1', s: 4.587}, length_m: 376.535, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: '46.0:1', s: 17.904}, goal: {lane: '29.0:2', s: 75.947}, length_m: 374.12, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: '31.0:-1', s: 57.098}, goal: {lane: '71.0:-2', s: 41.045}, length_m: 359.478, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: '69.0:-1', s: 112.628}, goal: {lane: '29.0:-1', s: 5.473}, length_m: 398.453, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: '5.0:-2', s: 0.0}, goal: {lane: '17.0:1', s: 16.319}, length_m: 291.667, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: '69.0:-2', s: 164.568}, goal: {lane: '81.0:1', s: 15.545}, length_m: 239.878, density: regular, scenario: null, seed: 1000021}
  - {start: {lane: '31.0:4', s: 57.651}, goal: {lane: '19.0:1', s: 27.19}, length_m: 341.106, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: '53.0:-1', s: 9.123}, goal: {lane: '72.0:-1', s: 10.744}, length_m: 348.172, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: '80.0:-1', s: 26.262}, goal: {lane: '46.0:-1', s: 23.579}, length_m: 303.769, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: '29.0:3', s: 7.106}, goal: {lane: '23.0:-1', s: 52.901}, length_m: 363.006, density: regular, scenario: null, seed: 1000032}
  - {start: {lane: '7.0:5', s: 13.444}, goal: {lane: '62.0:-2', s: 68.831}, length_m: 385.755, density: regular, scenario: null, seed: 1000033}
  - {start: {lane: '39.0:-4', s: 0.0}, goal: {lane: '3.0:-1', s: 78.322}, length_m: 381.374, density: regular, scenario: null, seed: 1000035}
  - {start: {lane: '61.0:-5', s: 17.576}, goal: {lane: '46.0:-1', s: 12.374}, length_m: 309.595, density: regular, scenario: null, seed: 1000038}
  - {start: {lane: '2.0:-1', s: 111.569}, goal: {lane: '21.0:-1', s: 19.856}, length_m: 375.764, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: '71.0:-2', s: 294.018}, goal: {lane: '83.0:-1', s: 174.877}, length_m: 264.246, density: regular, scenario: null, seed: 1000040}
  - {start: {lane: '2.0:-1', s: 76.051}, goal: {lane: '79.0:-1', s: 3.887}, length_m: 345.371, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: '7.0:5', s: 11.398}, goal: {lane: '54.0:-1', s: 43.446}, length_m: 290.483, density: regular, scenario: null, seed: 1000050}
  - {start: {lane: '7.0:-2', s: 4.15}, goal: {lane: '0.0:3', s: 46.63}, length_m: 292.092, density: regular, scenario: null, seed: 1000053}
