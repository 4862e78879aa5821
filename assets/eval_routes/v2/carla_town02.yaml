# Evaluation routes of carla_town02 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes carla_town02 --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: carla_town02
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: '9.0:1', s: 4.8}, goal: {lane: '0.0:-1', s: 65.265}, length_m: 297.283, density: regular, scenario: null, seed: 1000000}
  - {start: {lane: '9.0:1', s: 19.645}, goal: {lane: '4.0:1', s: 6.035}, length_m: 162.849, density: regular, scenario: null, seed: 1000002}
  - {start: {lane: '18.0:-1', s: 9.016}, goal: {lane: '3.0:1', s: 1.622}, length_m: 355.827, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: '1.0:1', s: 38.956}, goal: {lane: '19.0:1', s: 9.137}, length_m: 344.052, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: '11.0:1', s: 35.079}, goal: {lane: '11.0:-1', s: 64.8}, length_m: 313.937, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: '19.0:1', s: 58.756}, goal: {lane: '4.0:1', s: 7.357}, length_m: 203.538, density: regular, scenario: null, seed: 1000010}
  - {start: {lane: '18.0:-1', s: 19.552}, goal: {lane: '5.0:-1', s: 34.871}, length_m: 172.866, density: regular, scenario: null, seed: 1000012}
  - {start: {lane: '6.0:1', s: 10.119}, goal: {lane: '15.0:-1', s: 38.27}, length_m: 242.388, density: regular, scenario: null, seed: 1000013}
  - {start: {lane: '10.0:1', s: 25.101}, goal: {lane: '11.0:1', s: 34.897}, length_m: 314.648, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: '12.0:1', s: 81.058}, goal: {lane: '15.0:-1', s: 8.373}, length_m: 394.087, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: '12.0:1', s: 62.915}, goal: {lane: '6.0:-1', s: 6.472}, length_m: 354.24, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: '4.0:-1', s: 6.249}, goal: {lane: '10.0:-1', s: 12.752}, length_m: 241.09, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: '6.0:1', s: 8.703}, goal: {lane: '2.0:-1', s: 9.43}, length_m: 282.633, density: regular, scenario: null, seed: 1000022}
  - {start: {lane: '7.0:-1', s: 25.0}, goal: {lane: '12.0:1', s: 129.49}, length_m: 339.189, density: regular, scenario: null, seed: 1000024}
  - {start: {lane: '15.0:1', s: 33.019}, goal: {lane: '11.0:-1', s: 17.007}, length_m: 160.374, density: regular, scenario: null, seed: 1000025}
  - {start: {lane: '9.0:1', s: 8.758}, goal: {lane: '5.0:1', s: 44.574}, length_m: 251.824, density: regular, scenario: null, seed: 1000026}
  - {start: {lane: '11.0:-1', s: 50.03}, goal: {lane: '12.0:-1', s: 44.924}, length_m: 353.375, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: '12.0:-1', s: 36.844}, goal: {lane: '7.0:1', s: 14.287}, length_m: 347.427, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: '19.0:-1', s: 111.116}, goal: {lane: '13.0:1', s: 27.517}, length_m: 324.601, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: '5.0:-1', s: 3.215}, goal: {lane: '7.0:1', s: 12.873}, length_m: 228.023, density: regular, scenario: null, seed: 1000030}
  - {start: {lane: '19.0:1', s: 12.747}, goal: {lane: '10.0:1', s: 31.75}, length_m: 308.763, density: regular, scenario: null, seed: 1000031}
  - {start: {lane: '10.0:-1', s: 3.021}, goal: {lane: '11.0:1', s: 52.47}, length_m: 290.41, density: regular, scenario: null, seed: 1000032}
  - {start: {lane: '5.0:-1', s: 17.462}, goal: {lane: '7.0:-1', s: 31.828}, length_m: 399.257, density: regular, scenario: null, seed: 1000033}
  - {start: {lane: '19.0:-1', s: 72.946}, goal: {lane: '5.0:1', s: 59.379}, length_m: 301.972, density: regular, scenario: null, seed: 1000034}
  - {start: {lane: '11.0:1', s: 41.785}, goal: {lane: '18.0:1', s: 23.478}, length_m: 319.903, density: regular, scenario: null, seed: 1000035}
  - {start: {lane: '0.0:1', s: 86.905}, goal: {lane: '6.0:1', s: 16.058}, length_m: 350.037, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: '12.0:-1', s: 149.64}, goal: {lane: '11.0:1', s: 1.502}, length_m: 222.15, density: regular, scenario: null, seed: 1000041}
  - {start: {lane: '10.0:-1', s: 9.559}, goal: {lane: '0.0:-1', s: 22.249}, length_m: 264.085, density: regular, scenario: null, seed: 1000042}
  - {start: {lane: '11.0:1', s: 39.104}, goal: {lane: '15.0:-1', s: 40.38}, length_m: 191.155, density: regular, scenario: null, seed: 1000045}
  - {start: {lane: '0.0:1', s: 59.239}, goal: {lane: '16.0:-1', s: 9.814}, length_m: 335.609, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: '19.0:1', s: 42.221}, goal: {lane: '14.0:1', s: 5.529}, length_m: 348.433, density: regular, scenario: null, seed: 1000051}
  - {start: {lane: '14.0:-1', s: 14.837}, goal: {lane: '0.0:1', s: 4.036}, length_m: 236.68, density: regular, scenario: null, seed: 1000054}
  - {start: {lane: '15.0:1', s: 45.731}, goal: {lane: '11.0:-1', s: 19.683}, length_m: 150.338, density: regular, scenario: null, seed: 1000056}
  - {start: {lane: '12.0:-1', s: 149.262}, goal: {lane: '19.0:-1', s: 76.119}, length_m: 363.201, density: regular, scenario: null, seed: 1000057}
  - {start: {lane: '19.0:1', s: 61.741}, goal: {lane: '7.0:1', s: 3.923}, length_m: 331.628, density: regular, scenario: null, seed: 1000058}
  - {start: {lane: '4.0:-1', s: 14.998}, goal: {lane: '1.0:-1', s: 36.692}, length_m: 331.067, density: regular, scenario: null, seed: 1000059}
  - {start: {lane: '12.0:1', s: 72.472}, goal: {lane: '6.0:-1', s: 3.156}, length_m: 341.367, density: regular, scenario: null, seed: 1000060}
  - {start: {lane: '12.0:1', s: 130.873}, goal: {lane: '11.0:-1', s: 10.786}, length_m: 246.398, density: regular, scenario: null, seed: 1000061}
  - {start: {lane: '19.0:1', s: 57.851}, goal: {lane: '1.0:-1', s: 42.397}, length_m: 282.255, density: regular, scenario: null, seed: 1000063}
  - {start: {lane: '13.0:1', s: 24.268}, goal: {lane: '1.0:-1', s: 46.253}, length_m: 379.145, density: regular, scenario: null, seed: 1000064}
  - {start: {lane: '6.0:-1', s: 2.253}, goal: {lane: '0.0:1', s: 42.546}, length_m: 374.015, density: regular, scenario: null, seed: 1000066}
  - {start: {lane: '12.0:-1', s: 115.086}, goal: {lane: '18.0:1', s: 18.206}, length_m: 333.378, density: regular, scenario: null, seed: 1000067}
  - {start: {lane: '12.0:-1', s: 75.842}, goal: {lane: '11.0:1', s: 38.172}, length_m: 332.618, density: regular, scenario: null, seed: 1000068}
  - {start: {lane: '12.0:1', s: 80.143}, goal: {lane: '8.0:-1', s: 25.185}, length_m: 398.042, density: regular, scenario: null, seed: 1000070}
  - {start: {lane: '1.0:1', s: 15.949}, goal: {lane: '0.0:-1', s: 87.123}, length_m: 348.689, density: regular, scenario: null, seed: 1000072}
  - {start: {lane: '12.0:1', s: 123.641}, goal: {lane: '6.0:-1', s: 35.785}, length_m: 322.827, density: regular, scenario: null, seed: 1000073}
  - {start: {lane: '14.0:-1', s: 3.829}, goal: {lane: '18.0:1', s: 26.19}, length_m: 324.07, density: regular, scenario: null, seed: 1000075}
  - {start: {lane: '11.0:-1', s: 14.937}, goal: {lane: '12.0:1', s: 21.146}, length_m: 259.053, density: regular, scenario: null, seed: 1000076}
  - {start: {lane: '18.0:-1', s: 12.879}, goal: {lane: '15.0:-1', s: 56.745}, length_m: 344.069, density: regular, scenario: null, seed: 1000077}
  - {start: {lane: '17.0:-1', s: 4.723}, goal: {lane: '12.0:1', s: 7.828}, length_m: 390.612, density: regular, scenario: null, seed: 1000079}
