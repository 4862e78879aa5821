# Evaluation routes of town02 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes town02 --min-junctions 3 --min-turns 2 --split validation`; committed data, do not edit.
version: 2
town: town02
generator_seed: 2000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: 'jk:f0', s: 26.021}, goal: {lane: 'jf:f0', s: 36.095}, length_m: 322.142, density: regular, scenario: null, seed: 2000001}
  - {start: {lane: 'de:b0', s: 63.723}, goal: {lane: 'jf:b0', s: 13.214}, length_m: 395.582, density: regular, scenario: null, seed: 2000002}
  - {start: {lane: 'fi:b0', s: 58.629}, goal: {lane: 'bc:f0', s: 79.741}, length_m: 318.681, density: regular, scenario: null, seed: 2000004}
  - {start: {lane: 'fi:b0', s: 78.141}, goal: {lane: 'ki:f0', s: 5.912}, length_m: 201.341, density: regular, scenario: null, seed: 2000005}
  - {start: {lane: 'ej:b0', s: 22.16}, goal: {lane: 'jf:f0', s: 11.129}, length_m: 311.561, density: regular, scenario: null, seed: 2000006}
  - {start: {lane: 'bc:b0', s: 15.589}, goal: {lane: 'cf:b0', s: 24.958}, length_m: 317.939, density: regular, scenario: null, seed: 2000008}
  - {start: {lane: 'ad:f0', s: 60.996}, goal: {lane: 'jk:f0', s: 51.756}, length_m: 219.306, density: regular, scenario: null, seed: 2000012}
  - {start: {lane: 'fi:f0', s: 52.993}, goal: {lane: 'eh:f0', s: 17.93}, length_m: 282.029, density: regular, scenario: null, seed: 2000013}
  - {start: {lane: 'de:b0', s: 55.803}, goal: {lane: 'jk:f0', s: 24.421}, length_m: 359.232, density: regular, scenario: null, seed: 2000015}
  - {start: {lane: 'eh:b0', s: 55.42}, goal: {lane: 'bc:b0', s: 62.958}, length_m: 310.607, density: regular, scenario: null, seed: 2000017}
  - {start: {lane: 'eh:f0', s: 76.314}, goal: {lane: 'ab:b0', s: 14.36}, length_m: 350.162, density: regular, scenario: null, seed: 2000020}
  - {start: {lane: 'ki:b0', s: 24.535}, goal: {lane: 'cf:b0', s: 3.759}, length_m: 186.793, density: regular, scenario: null, seed: 2000021}
  - {start: {lane: 'ab:f0', s: 28.781}, goal: {lane: 'eh:b0', s: 11.972}, length_m: 358.805, density: regular, scenario: null, seed: 2000024}
  - {start: {lane: 'cf:b0', s: 15.598}, goal: {lane: 'jk:f0', s: 13.938}, length_m: 335.932, density: regular, scenario: null, seed: 2000027}
  - {start: {lane: 'bc:f0', s: 45.46}, goal: {lane: 'eh:b0', s: 27.291}, length_m: 377.445, density: regular, scenario: null, seed: 2000029}
  - {start: {lane: 'ki:f0', s: 3.043}, goal: {lane: 'dg:f0', s: 11.96}, length_m: 372.487, density: regular, scenario: null, seed: 2000030}
  - {start: {lane: 'jf:f0', s: 15.291}, goal: {lane: 'de:b0', s: 18.326}, length_m: 340.627, density: regular, scenario: null, seed: 2000031}
  - {start: {lane: 'dg:f0', s: 78.105}, goal: {lane: 'ab:b0', s: 53.451}, length_m: 373.916, density: regular, scenario: null, seed: 2000032}
  - {start: {lane: 'bc:b0', s: 83.807}, goal: {lane: 'fi:f0', s: 26.411}, length_m: 245.673, density: regular, scenario: null, seed: 2000033}
  - {start: {lane: 'fi:f0', s: 27.768}, goal: {lane: 'jk:f0', s: 32.418}, length_m: 365.741, density: regular, scenario: null, seed: 2000035}
  - {start: {lane: 'jk:b0', s: 67.908}, goal: {lane: 'dg:f0', s: 68.194}, length_m: 254.332, density: regular, scenario: null, seed: 2000036}
  - {start: {lane: 'fi:b0', s: 11.751}, goal: {lane: 'dg:f0', s: 81.948}, length_m: 379.243, density: regular, scenario: null, seed: 2000039}
  - {start: {lane: 'jk:f0', s: 63.711}, goal: {lane: 'eh:f0', s: 59.327}, length_m: 378.709, density: regular, scenario: null, seed: 2000040}
  - {start: {lane: 'jk:b0', s: 15.902}, goal: {lane: 'ab:b0', s: 25.29}, length_m: 257.457, density: regular, scenario: null, seed: 2000042}
  - {start: {lane: 'eh:f0', s: 31.28}, goal: {lane: 'jf:f0', s: 4.263}, length_m: 241.052, density: regular, scenario: null, seed: 2000044}
  - {start: {lane: 'ej:b0', s: 12.884}, goal: {lane: 'jf:b0', s: 35.922}, length_m: 344.129, density: regular, scenario: null, seed: 2000045}
  - {start: {lane: 'eh:f0', s: 25.887}, goal: {lane: 'jf:f0', s: 16.614}, length_m: 258.796, density: regular, scenario: null, seed: 2000046}
  - {start: {lane: 'be:f0', s: 32.642}, goal: {lane: 'bc:f0', s: 12.306}, length_m: 321.732, density: regular, scenario: null, seed: 2000047}
  - {start: {lane: 'ab:b0', s: 60.655}, goal: {lane: 'fi:f0', s: 23.514}, length_m: 335.928, density: regular, scenario: null, seed: 2000050}
  - {start: {lane: 'ab:f0', s: 32.517}, goal: {lane: 'ad:b0', s: 5.261}, length_m: 224.812, density: regular, scenario: null, seed: 2000051}
  - {start: {lane: 'eh:f0', s: 5.688}, goal: {lane: 'fi:f0', s: 48.041}, length_m: 359.445, density: regular, scenario: null, seed: 2000054}
  - {start: {lane: 'eh:b0', s: 76.278}, goal: {lane: 'dg:b0', s: 8.796}, length_m: 328.609, density: regular, scenario: null, seed: 2000056}
  - {start: {lane: 'gh:f0', s: 61.976}, goal: {lane: 'ab:b0', s: 2.412}, length_m: 229.482, density: regular, scenario: null, seed: 2000057}
  - {start: {lane: 'de:f0', s: 18.408}, goal: {lane: 'jk:b0', s: 64.853}, length_m: 294.514, density: regular, scenario: null, seed: 2000058}
  - {start: {lane: 'ki:f0', s: 15.742}, goal: {lane: 'ab:b0', s: 35.834}, length_m: 377.684, density: regular, scenario: null, seed: 2000061}
  - {start: {lane: 'gh:f0', s: 59.313}, goal: {lane: 'ej:b0', s: 38.607}, length_m: 233.34, density: regular, scenario: null, seed: 2000062}
  - {start: {lane: 'gh:b0', s: 34.321}, goal: {lane: 'jk:f0', s: 82.621}, length_m: 375.368, density: regular, scenario: null, seed: 2000063}
  - {start: {lane: 'jk:b0', s: 33.58}, goal: {lane: 'bc:f0', s: 50.14}, length_m: 259.129, density: regular, scenario: null, seed: 2000066}
  - {start: {lane: 'hk:f0', s: 13.827}, goal: {lane: 'de:b0', s: 61.794}, length_m: 267.013, density: regular, scenario: null, seed: 2000069}
  - {start: {lane: 'be:f0', s: 51.629}, goal: {lane: 'ki:f0', s: 24.75}, length_m: 221.19, density: regular, scenario: null, seed: 2000070}
  - {start: {lane: 'dg:f0', s: 22.659}, goal: {lane: 'ej:b0', s: 1.999}, length_m: 342.91, density: regular, scenario: null, seed: 2000071}
  - {start: {lane: 'cf:f0', s: 16.763}, goal: {lane: 'eh:f0', s: 54.401}, length_m: 231.184, density: regular, scenario: null, seed: 2000072}
  - {start: {lane: 'de:f0', s: 47.986}, goal: {lane: 'ad:b0', s: 45.107}, length_m: 379.189, density: regular, scenario: null, seed: 2000073}
  - {start: {lane: 'be:f0', s: 45.452}, goal: {lane: 'jk:b0', s: 41.586}, length_m: 250.18, density: regular, scenario: null, seed: 2000075}
  - {start: {lane: 'jk:b0', s: 79.165}, goal: {lane: 'cf:f0', s: 8.736}, length_m: 276.163, density: regular, scenario: null, seed: 2000080}
  - {start: {lane: 'bc:b0', s: 74.2}, goal: {lane: 'eh:b0', s: 12.728}, length_m: 339.643, density: regular, scenario: null, seed: 2000082}
  - {start: {lane: 'gh:f0', s: 10.054}, goal: {lane: 'jk:f0', s: 54.759}, length_m: 287.274, density: regular, scenario: null, seed: 2000084}
  - {start: {lane: 'eh:b0', s: 9.316}, goal: {lane: 'fi:f0', s: 73.177}, length_m: 271.907, density: regular, scenario: null, seed: 2000085}
  - {start: {lane: 'jk:b0', s: 73.968}, goal: {lane: 'ab:f0', s: 25.055}, length_m: 283.656, density: regular, scenario: null, seed: 2000086}
  - {start: {lane: 'ad:b0', s: 38.064}, goal: {lane: 'hk:f0', s: 29.947}, length_m: 359.452, density: regular, scenario: null, seed: 2000089}
