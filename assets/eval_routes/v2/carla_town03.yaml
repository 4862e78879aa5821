# Evaluation routes of carla_town03 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes carla_town03 --min-junctions 3 --min-turns 3`; committed data, do not edit.
version: 2
town: carla_town03
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 3
routes:
  - {start: {lane: '3.0:3', s: 77.483}, goal: {lane: '20.0:1', s: 4.587}, length_m: 376.535, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: '46.0:1', s: 17.904}, goal: {lane: '29.0:2', s: 75.947}, length_m: 374.12, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: '31.0:-1', s: 57.098}, goal: {lane: '71.0:-2', s: 41.045}, length_m: 359.478, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: '53.0:-1', s: 9.123}, goal: {lane: '72.0:-1', s: 10.744}, length_m: 348.172, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: '80.0:-1', s: 26.262}, goal: {lane: '46.0:-1', s: 23.579}, length_m: 303.769, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: '61.0:-5', s: 17.576}, goal: {lane: '46.0:-1', s: 12.374}, length_m: 309.595, density: regular, scenario: null, seed: 1000038}
  - {start: {lane: '2.0:-1', s: 111.569}, goal: {lane: '21.0:-1', s: 19.856}, length_m: 375.764, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: '2.0:-1', s: 76.051}, goal: {lane: '79.0:-1', s: 3.887}, length_m: 345.371, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: '61.0:-4', s: 41.386}, goal: {lane: '49.0:-4', s: 35.663}, length_m: 316.714, density: regular, scenario: null, seed: 1000057}
  - {start: {lane: '4.0:-1', s: 86.233}, goal: {lane: '73.0:-2', s: 1.443}, length_m: 183.653, density: regular, scenario: null, seed: 1000062}
  - {start: {lane: '18.0:1', s: 3.693}, goal: {lane: '16.0:4', s: 8.486}, length_m: 338.6, density: regular, scenario: null, seed: 1000066}
  - {start: {lane: '63.0:-1', s: 7.622}, goal: {lane: '4.0:2', s: 55.688}, length_m: 316.904, density: regular, scenario: null, seed: 1000068}
  - {start: {lane: '81.0:1', s: 8.869}, goal: {lane: '80.0:-1', s: 15.211}, length_m: 252.299, density: regular, scenario: null, seed: 1000078}
  - {start: {lane: '32.0:-2', s: 4.535}, goal: {lane: '52.0:4', s: 1.111}, length_m: 380.203, density: regular, scenario: null, seed: 1000081}
  - {start: {lane: '35.0:4', s: 1.573}, goal: {lane: '19.0:1', s: 36.998}, length_m: 298.439, density: regular, scenario: null, seed: 1000088}
  - {start: {lane: '2.0:-2', s: 102.263}, goal: {lane: '3.0:2', s: 96.526}, length_m: 377.431, density: regular, scenario: null, seed: 1000090}
  - {start: {lane: '3.0:2', s: 49.49}, goal: {lane: '4.0:-2', s: 44.447}, length_m: 385.846, density: regular, scenario: null, seed: 1000091}
  - {start: {lane: '3.0:3', s: 44.455}, goal: {lane: '69.0:-2', s: 2.204}, length_m: 370.97, density: regular, scenario: null, seed: 1000100}
  - {start: {lane: '69.0:-2', s: 42.715}, goal: {lane: '61.0:-4', s: 24.581}, length_m: 372.782, density: regular, scenario: null, seed: 1000105}
  - {start: {lane: '30.0:-2', s: 3.196}, goal: {lane: '8.0:-2', s: 2.972}, length_m: 301.955, density: regular, scenario: null, seed: 1000123}
  - {start: {lane: '2.0:-1', s: 92.586}, goal: {lane: '3.0:3', s: 99.628}, length_m: 398.18, density: regular, scenario: null, seed: 1000140}
  - {start: {lane: '31.0:-2', s: 3.038}, goal: {lane: '83.0:-1', s: 11.377}, length_m: 330.533, density: regular, scenario: null, seed: 1000141}
  - {start: {lane: '32.0:-2', s: 5.434}, goal: {lane: '83.0:-1', s: 31.34}, length_m: 247.618, density: regular, scenario: null, seed: 1000142}
  - {start: {lane: '1.0:3', s: 42.755}, goal: {lane: '2.0:3', s: 20.859}, length_m: 255.83, density: regular, scenario: null, seed: 1000144}
  - {start: {lane: '69.0:-2', s: 120.235}, goal: {lane: '17.0:-1', s: 9.136}, length_m: 340.451, density: regular, scenario: null, seed: 1000155}
  - {start: {lane: '82.0:-1', s: 21.886}, goal: {lane: '18.0:-1', s: 47.945}, length_m: 288.328, density: regular, scenario: null, seed: 1000157}
  - {start: {lane: '1.0:3', s: 21.151}, goal: {lane: '3.0:-1', s: 25.702}, length_m: 294.389, density: regular, scenario: null, seed: 1000172}
  - {start: {lane: '81.0:1', s: 16.395}, goal: {lane: '61.0:-5', s: 15.719}, length_m: 351.76, density: regular, scenario: null, seed: 1000175}
  - {start: {lane: '48.0:1', s: 45.338}, goal: {lane: '8.0:4', s: 7.843}, length_m: 388.396, density: regular, scenario: null, seed: 1000185}
  - {start: {lane: '0.0:3', s: 28.455}, goal: {lane: '3.0:-1', s: 62.942}, length_m: 383.721, density: regular, scenario: null, seed: 1000190}
  - {start: {lane: '0.0:-1', s: 3.038}, goal: {lane: '80.0:1', s: 15.51}, length_m: 372.187, density: regular, scenario: null, seed: 1000196}
  - {start: {lane: '81.0:-1', s: 2.197}, goal: {lane: '17.0:-1', s: 38.683}, length_m: 383.052, density: regular, scenario: null, seed: 1000198}
  - {start: {lane: '48.0:-1', s: 51.142}, goal: {lane: '20.0:1', s: 80.623}, length_m: 328.095, density: regular, scenario: null, seed: 1000200}
  - {start: {lane: '69.0:-2', s: 218.278}, goal: {lane: '17.0:-1', s: 2.642}, length_m: 235.914, density: regular, scenario: null, seed: 1000201}
  - {start: {lane: '31.0:-1', s: 24.468}, goal: {lane: '70.0:2', s: 1.905}, length_m: 364.798, density: regular, scenario: null, seed: 1000205}
  - {start: {lane: '71.0:2', s: 297.924}, goal: {lane: '31.0:5', s: 11.172}, length_m: 341.53, density: regular, scenario: null, seed: 1000206}
  - {start: {lane: '6.0:-2', s: 12.021}, goal: {lane: '29.0:2', s: 50.766}, length_m: 390.193, density: regular, scenario: null, seed: 1000218}
  - {start: {lane: '47.0:-1', s: 33.166}, goal: {lane: '46.0:1', s: 24.272}, length_m: 370.385, density: regular, scenario: null, seed: 1000220}
  - {start: {lane: '47.0:1', s: 17.679}, goal: {lane: '17.0:-1', s: 13.946}, length_m: 226.239, density: regular, scenario: null, seed: 1000225}
  - {start: {lane: '63.0:-1', s: 4.493}, goal: {lane: '4.0:2', s: 100.701}, length_m: 365.046, density: regular, scenario: null, seed: 1000233}
  - {start: {lane: '3.0:3', s: 3.604}, goal: {lane: '2.0:-1', s: 70.37}, length_m: 344.873, density: regular, scenario: null, seed: 1000240}
  - {start: {lane: '35.0:4', s: 6.386}, goal: {lane: '31.0:4', s: 21.603}, length_m: 371.304, density: regular, scenario: null, seed: 1000252}
  - {start: {lane: '30.0:-1', s: 33.861}, goal: {lane: '29.0:3', s: 81.083}, length_m: 326.429, density: regular, scenario: null, seed: 1000263}
  - {start: {lane: '82.0:-1', s: 43.768}, goal: {lane: '29.0:2', s: 65.404}, length_m: 363.961, density: regular, scenario: null, seed: 1000265}
  - {start: {lane: '29.0:-2', s: 41.042}, goal: {lane: '69.0:-2', s: 117.624}, length_m: 368.184, density: regular, scenario: null, seed: 1000267}
  - {start: {lane: '49.0:-4', s: 3.341}, goal: {lane: '73.0:-2', s: 27.195}, length_m: 375.203, density: regular, scenario: null, seed: 1000269}
  - {start: {lane: '29.0:-2', s: 10.049}, goal: {lane: '80.0:-1', s: 6.2}, length_m: 285.045, density: regular, scenario: null, seed: 1000270}
  - {start: {lane: '20.0:-1', s: 70.882}, goal: {lane: '20.0:1', s: 63.097}, length_m: 359.472, density: regular, scenario: null, seed: 1000271}
  - {start: {lane: '3.0:3', s: 96.016}, goal: {lane: '3.0:-1', s: 72.266}, length_m: 363.338, density: regular, scenario: null, seed: 1000280}
  - {start: {lane: '4.0:-1', s: 89.565}, goal: {lane: '4.0:3', s: 81.032}, length_m: 328.648, density: regular, scenario: null, seed: 1000285}
