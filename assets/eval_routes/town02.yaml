# Evaluation routes of town02 (format v1): generated once by
# `python -m covlm_mj.evaluation.routes town02`; committed data, do not edit by hand.
version: 1
town: town02
generator_seed: 1000000
routes:
  - {start: {lane: 'de:b0', s: 13.972}, goal: {lane: 'hk:f0', s: 27.13}, length_m: 302.204, density: regular, scenario: null, seed: 1000000}
  - {start: {lane: 'cf:b0', s: 65.367}, goal: {lane: 'eh:f0', s: 21.572}, length_m: 245.251, density: regular, scenario: null, seed: 1000001}
  - {start: {lane: 'de:b0', s: 57.176}, goal: {lane: 'bc:f0', s: 16.98}, length_m: 217.85, density: regular, scenario: null, seed: 1000002}
  - {start: {lane: 'eh:b0', s: 50.484}, goal: {lane: 'cf:f0', s: 43.363}, length_m: 290.925, density: regular, scenario: null, seed: 1000003}
  - {start: {lane: 'bc:f0', s: 14.737}, goal: {lane: 'de:b0', s: 67.908}, length_m: 351.217, density: regular, scenario: null, seed: 1000004}
  - {start: {lane: 'fi:b0', s: 35.59}, goal: {lane: 'cf:f0', s: 2.161}, length_m: 368.163, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: 'bc:b0', s: 60.865}, goal: {lane: 'eh:b0', s: 8.459}, length_m: 348.709, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: 'jk:b0', s: 84.395}, goal: {lane: 'bc:f0', s: 41.817}, length_m: 199.991, density: regular, scenario: null, seed: 1000007}
  - {start: {lane: 'jk:b0', s: 67.248}, goal: {lane: 'ki:b0', s: 37.418}, length_m: 227.238, density: regular, scenario: null, seed: 1000008}
  - {start: {lane: 'dg:f0', s: 49.019}, goal: {lane: 'jk:f0', s: 87.923}, length_m: 390.996, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: 'ki:b0', s: 15.648}, goal: {lane: 'fi:f0', s: 21.176}, length_m: 207.596, density: regular, scenario: null, seed: 1000010}
  - {start: {lane: 'ab:b0', s: 43.66}, goal: {lane: 'hk:f0', s: 38.298}, length_m: 367.23, density: regular, scenario: null, seed: 1000011}
  - {start: {lane: 'gh:f0', s: 59.438}, goal: {lane: 'jk:b0', s: 76.486}, length_m: 161.571, density: regular, scenario: null, seed: 1000012}
  - {start: {lane: 'cf:f0', s: 23.028}, goal: {lane: 'jk:b0', s: 57.805}, length_m: 277.823, density: regular, scenario: null, seed: 1000013}
  - {start: {lane: 'ej:f0', s: 25.467}, goal: {lane: 'ab:b0', s: 37.251}, length_m: 320.83, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: 'eh:f0', s: 41.804}, goal: {lane: 'ki:b0', s: 11.927}, length_m: 391.238, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: 'eh:f0', s: 32.447}, goal: {lane: 'jf:b0', s: 6.867}, length_m: 302.99, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: 'be:b0', s: 53.797}, goal: {lane: 'de:f0', s: 56.797}, length_m: 271.57, density: regular, scenario: null, seed: 1000017}
  - {start: {lane: 'eh:f0', s: 14.962}, goal: {lane: 'jk:b0', s: 88.609}, length_m: 237.693, density: regular, scenario: null, seed: 1000018}
  - {start: {lane: 'ad:b0', s: 17.969}, goal: {lane: 'jk:f0', s: 30.114}, length_m: 318.737, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: 'cf:b0', s: 26.314}, goal: {lane: 'de:b0', s: 31.225}, length_m: 287.98, density: regular, scenario: null, seed: 1000020}
  - {start: {lane: 'eh:b0', s: 62.573}, goal: {lane: 'bc:b0', s: 30.386}, length_m: 270.882, density: regular, scenario: null, seed: 1000021}
  - {start: {lane: 'cf:f0', s: 19.807}, goal: {lane: 'gh:b0', s: 56.527}, length_m: 334.289, density: regular, scenario: null, seed: 1000022}
  - {start: {lane: 'ad:b0', s: 47.428}, goal: {lane: 'eh:f0', s: 67.164}, length_m: 277.782, density: regular, scenario: null, seed: 1000023}
  - {start: {lane: 'cf:f0', s: 41.813}, goal: {lane: 'ab:b0', s: 54.692}, length_m: 290.448, density: regular, scenario: null, seed: 1000024}
  - {start: {lane: 'fi:b0', s: 52.208}, goal: {lane: 'bc:b0', s: 17.812}, length_m: 165.127, density: regular, scenario: null, seed: 1000025}
  - {start: {lane: 'de:b0', s: 25.491}, goal: {lane: 'bc:f0', s: 60.176}, length_m: 292.731, density: regular, scenario: null, seed: 1000026}
  - {start: {lane: 'ej:b0', s: 25.714}, goal: {lane: 'fi:f0', s: 46.113}, length_m: 347.467, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: 'dg:b0', s: 19.0}, goal: {lane: 'hk:f0', s: 11.962}, length_m: 290.531, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: 'hk:f0', s: 29.59}, goal: {lane: 'dg:f0', s: 56.758}, length_m: 335.738, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: 'ad:b0', s: 3.447}, goal: {lane: 'de:b0', s: 19.817}, length_m: 268.438, density: regular, scenario: null, seed: 1000030}
  - {start: {lane: 'ki:f0', s: 3.395}, goal: {lane: 'bc:b0', s: 77.179}, length_m: 327.83, density: regular, scenario: null, seed: 1000031}
  - {start: {lane: 'de:b0', s: 6.418}, goal: {lane: 'hk:f0', s: 29.653}, length_m: 312.281, density: regular, scenario: null, seed: 1000032}
  - {start: {lane: 'be:f0', s: 18.726}, goal: {lane: 'ab:b0', s: 19.704}, length_m: 399.548, density: regular, scenario: null, seed: 1000033}
  - {start: {lane: 'gh:f0', s: 40.673}, goal: {lane: 'jf:f0', s: 33.395}, length_m: 241.268, density: regular, scenario: null, seed: 1000034}
  - {start: {lane: 'jf:b0', s: 21.476}, goal: {lane: 'cf:f0', s: 59.519}, length_m: 330.111, density: regular, scenario: null, seed: 1000035}
  - {start: {lane: 'eh:f0', s: 9.603}, goal: {lane: 'ad:b0', s: 2.161}, length_m: 290.604, density: regular, scenario: null, seed: 1000036}
  - {start: {lane: 'gh:f0', s: 66.122}, goal: {lane: 'jk:f0', s: 34.118}, length_m: 210.565, density: regular, scenario: null, seed: 1000037}
  - {start: {lane: 'dg:b0', s: 32.689}, goal: {lane: 'ad:f0', s: 18.847}, length_m: 358.75, density: regular, scenario: null, seed: 1000038}
  - {start: {lane: 'ab:b0', s: 66.572}, goal: {lane: 'hk:b0', s: 17.146}, length_m: 372.666, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: 'fi:f0', s: 82.793}, goal: {lane: 'eh:b0', s: 81.613}, length_m: 206.866, density: regular, scenario: null, seed: 1000040}
  - {start: {lane: 'dg:b0', s: 77.168}, goal: {lane: 'bc:f0', s: 1.684}, length_m: 202.085, density: regular, scenario: null, seed: 1000041}
  - {start: {lane: 'de:b0', s: 20.306}, goal: {lane: 'eh:f0', s: 18.561}, length_m: 340.323, density: regular, scenario: null, seed: 1000042}
  - {start: {lane: 'jk:f0', s: 16.002}, goal: {lane: 'fi:b0', s: 51.68}, length_m: 199.724, density: regular, scenario: null, seed: 1000043}
  - {start: {lane: 'eh:f0', s: 33.825}, goal: {lane: 'cf:b0', s: 21.359}, length_m: 310.126, density: regular, scenario: null, seed: 1000044}
  - {start: {lane: 'jf:b0', s: 20.098}, goal: {lane: 'ki:f0', s: 27.316}, length_m: 171.264, density: regular, scenario: null, seed: 1000045}
  - {start: {lane: 'gh:b0', s: 25.89}, goal: {lane: 'ad:b0', s: 6.433}, length_m: 174.566, density: regular, scenario: null, seed: 1000046}
  - {start: {lane: 'bc:b0', s: 0.366}, goal: {lane: 'ab:b0', s: 46.6}, length_m: 156.234, density: regular, scenario: null, seed: 1000047}
  - {start: {lane: 'ab:b0', s: 45.379}, goal: {lane: 'hk:f0', s: 31.73}, length_m: 358.943, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: 'bc:b0', s: 13.89}, goal: {lane: 'cf:b0', s: 29.519}, length_m: 324.199, density: regular, scenario: null, seed: 1000049}
