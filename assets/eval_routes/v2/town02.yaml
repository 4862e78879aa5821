# Evaluation routes of town02 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes town02 --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: town02
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: 'fi:b0', s: 35.59}, goal: {lane: 'cf:f0', s: 2.161}, length_m: 368.163, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: 'bc:b0', s: 60.865}, goal: {lane: 'eh:b0', s: 8.459}, length_m: 348.709, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: 'jk:b0', s: 84.395}, goal: {lane: 'bc:f0', s: 41.817}, length_m: 199.991, density: regular, scenario: null, seed: 1000007}
  - {start: {lane: 'dg:f0', s: 49.019}, goal: {lane: 'jk:f0', s: 87.923}, length_m: 390.996, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: 'ki:b0', s: 15.648}, goal: {lane: 'fi:f0', s: 21.176}, length_m: 207.596, density: regular, scenario: null, seed: 1000010}
  - {start: {lane: 'ab:b0', s: 43.66}, goal: {lane: 'hk:f0', s: 38.298}, length_m: 367.23, density: regular, scenario: null, seed: 1000011}
  - {start: {lane: 'eh:f0', s: 41.804}, goal: {lane: 'ki:b0', s: 11.927}, length_m: 391.238, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: 'eh:f0', s: 32.447}, goal: {lane: 'jf:b0', s: 6.867}, length_m: 302.99, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: 'ad:b0', s: 17.969}, goal: {lane: 'jk:f0', s: 30.114}, length_m: 318.737, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: 'eh:b0', s: 62.573}, goal: {lane: 'bc:b0', s: 30.386}, length_m: 270.882, density: regular, scenario: null, seed: 1000021}
  - {start: {lane: 'cf:f0', s: 19.807}, goal: {lane: 'gh:b0', s: 56.527}, length_m: 334.289, density: regular, scenario: null, seed: 1000022}
  - {start: {lane: 'cf:f0', s: 41.813}, goal: {lane: 'ab:b0', s: 54.692}, length_m: 290.448, density: regular, scenario: null, seed: 1000024}
  - {start: {lane: 'ej:b0', s: 25.714}, goal: {lane: 'fi:f0', s: 46.113}, length_m: 347.467, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: 'dg:b0', s: 19.0}, goal: {lane: 'hk:f0', s: 11.962}, length_m: 290.531, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: 'hk:f0', s: 29.59}, goal: {lane: 'dg:f0', s: 56.758}, length_m: 335.738, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: 'be:f0', s: 18.726}, goal: {lane: 'ab:b0', s: 19.704}, length_m: 399.548, density: regular, scenario: null, seed: 1000033}
  - {start: {lane: 'gh:f0', s: 40.673}, goal: {lane: 'jf:f0', s: 33.395}, length_m: 241.268, density: regular, scenario: null, seed: 1000034}
  - {start: {lane: 'jf:b0', s: 21.476}, goal: {lane: 'cf:f0', s: 59.519}, length_m: 330.111, density: regular, scenario: null, seed: 1000035}
  - {start: {lane: 'gh:f0', s: 66.122}, goal: {lane: 'jk:f0', s: 34.118}, length_m: 210.565, density: regular, scenario: null, seed: 1000037}
  - {start: {lane: 'dg:b0', s: 32.689}, goal: {lane: 'ad:f0', s: 18.847}, length_m: 358.75, density: regular, scenario: null, seed: 1000038}
  - {start: {lane: 'ab:b0', s: 66.572}, goal: {lane: 'hk:b0', s: 17.146}, length_m: 372.666, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: 'dg:b0', s: 77.168}, goal: {lane: 'bc:f0', s: 1.684}, length_m: 202.085, density: regular, scenario: null, seed: 1000041}
  - {start: {lane: 'de:b0', s: 20.306}, goal: {lane: 'eh:f0', s: 18.561}, length_m: 340.323, density: regular, scenario: null, seed: 1000042}
  - {start: {lane: 'eh:f0', s: 33.825}, goal: {lane: 'cf:b0', s: 21.359}, length_m: 310.126, density: regular, scenario: null, seed: 1000044}
  - {start: {lane: 'ab:b0', s: 45.379}, goal: {lane: 'hk:f0', s: 31.73}, length_m: 358.943, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: 'bc:b0', s: 13.89}, goal: {lane: 'cf:b0', s: 29.519}, length_m: 324.199, density: regular, scenario: null, seed: 1000049}
  - {start: {lane: 'be:f0', s: 15.876}, goal: {lane: 'jk:b0', s: 72.622}, length_m: 310.792, density: regular, scenario: null, seed: 1000050}
  - {start: {lane: 'dg:b0', s: 76.973}, goal: {lane: 'cf:b0', s: 49.997}, length_m: 276.57, density: regular, scenario: null, seed: 1000057}
  - {start: {lane: 'ki:b0', s: 16.443}, goal: {lane: 'dg:f0', s: 6.902}, length_m: 293.528, density: regular, scenario: null, seed: 1000058}
  - {start: {lane: 'ad:b0', s: 43.128}, goal: {lane: 'hk:f0', s: 22.991}, length_m: 347.432, density: regular, scenario: null, seed: 1000059}
  - {start: {lane: 'eh:b0', s: 37.376}, goal: {lane: 'fi:b0', s: 6.657}, length_m: 286.373, density: regular, scenario: null, seed: 1000060}
  - {start: {lane: 'bc:b0', s: 79.452}, goal: {lane: 'gh:b0', s: 1.701}, length_m: 225.795, density: regular, scenario: null, seed: 1000062}
  - {start: {lane: 'hk:b0', s: 15.407}, goal: {lane: 'bc:f0', s: 63.421}, length_m: 291.06, density: regular, scenario: null, seed: 1000063}
  - {start: {lane: 'jk:f0', s: 55.227}, goal: {lane: 'dg:f0', s: 69.236}, length_m: 366.101, density: regular, scenario: null, seed: 1000064}
  - {start: {lane: 'be:b0', s: 5.127}, goal: {lane: 'ej:b0', s: 24.378}, length_m: 346.319, density: regular, scenario: null, seed: 1000066}
  - {start: {lane: 'dg:f0', s: 59.348}, goal: {lane: 'jk:f0', s: 58.068}, length_m: 350.812, density: regular, scenario: null, seed: 1000067}
  - {start: {lane: 'eh:f0', s: 39.111}, goal: {lane: 'fi:f0', s: 51.645}, length_m: 329.626, density: regular, scenario: null, seed: 1000068}
  - {start: {lane: 'eh:f0', s: 41.332}, goal: {lane: 'jk:f0', s: 53.952}, length_m: 395.713, density: regular, scenario: null, seed: 1000070}
  - {start: {lane: 'bc:f0', s: 48.536}, goal: {lane: 'dg:f0', s: 7.618}, length_m: 346.651, density: regular, scenario: null, seed: 1000071}
  - {start: {lane: 'bc:b0', s: 24.919}, goal: {lane: 'fi:f0', s: 86.702}, length_m: 364.852, density: regular, scenario: null, seed: 1000072}
  - {start: {lane: 'eh:b0', s: 63.765}, goal: {lane: 'bc:b0', s: 92.282}, length_m: 331.586, density: regular, scenario: null, seed: 1000073}
  - {start: {lane: 'bc:f0', s: 7.282}, goal: {lane: 'eh:f0', s: 10.404}, length_m: 300.691, density: regular, scenario: null, seed: 1000074}
  - {start: {lane: 'jk:b0', s: 14.323}, goal: {lane: 'hk:b0', s: 35.138}, length_m: 332.883, density: regular, scenario: null, seed: 1000075}
  - {start: {lane: 'jf:f0', s: 7.677}, goal: {lane: 'eh:b0', s: 12.631}, length_m: 262.022, density: regular, scenario: null, seed: 1000076}
  - {start: {lane: 'gh:f0', s: 39.15}, goal: {lane: 'eh:f0', s: 85.964}, length_m: 355.384, density: regular, scenario: null, seed: 1000077}
  - {start: {lane: 'hk:f0', s: 7.09}, goal: {lane: 'de:b0', s: 31.157}, length_m: 243.113, density: regular, scenario: null, seed: 1000078}
  - {start: {lane: 'fi:b0', s: 78.694}, goal: {lane: 'gh:f0', s: 25.895}, length_m: 365.771, density: regular, scenario: null, seed: 1000079}
  - {start: {lane: 'jf:f0', s: 12.724}, goal: {lane: 'be:b0', s: 1.406}, length_m: 349.296, density: regular, scenario: null, seed: 1000081}
  - {start: {lane: 'jk:b0', s: 21.382}, goal: {lane: 'ab:b0', s: 56.814}, length_m: 283.501, density: regular, scenario: null, seed: 1000082}
  - {start: {lane: 'eh:f0', s: 10.913}, goal: {lane: 'fi:f0', s: 38.904}, length_m: 345.083, density: regular, scenario: null, seed: 1000083}
