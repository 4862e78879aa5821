# Evaluation routes of carla_town10hd (format v2): generated once by
# `python -m covlm_mj.evaluation.routes carla_town10hd --min-junctions 3 --min-turns 2`; committed data, do not edit.
version: 2
town: carla_town10hd
generator_seed: 1000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: '6.0:1', s: 16.719}, goal: {lane: '10.0:2', s: 76.684}, length_m: 352.499, density: regular, scenario: null, seed: 1000000}
  - {start: {lane: '11.0:1', s: 11.565}, goal: {lane: '12.0:1', s: 31.269}, length_m: 307.107, density: regular, scenario: null, seed: 1000003}
  - {start: {lane: '1.0:2', s: 72.534}, goal: {lane: '13.0:2', s: 4.849}, length_m: 345.621, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: '15.0:1', s: 0.0}, goal: {lane: '10.0:-1', s: 117.121}, length_m: 333.709, density: regular, scenario: null, seed: 1000008}
  - {start: {lane: '10.0:-1', s: 64.887}, goal: {lane: '5.0:-1', s: 73.582}, length_m: 394.927, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: '1.0:-1', s: 74.724}, goal: {lane: '5.0:1', s: 55.632}, length_m: 398.971, density: regular, scenario: null, seed: 1000011}
  - {start: {lane: '20.0:-2', s: 41.811}, goal: {lane: '1.0:2', s: 58.523}, length_m: 184.46, density: regular, scenario: null, seed: 1000012}
  - {start: {lane: '7.0:-2', s: 11.511}, goal: {lane: '21.0:-2', s: 12.734}, length_m: 330.276, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: '10.0:2', s: 38.811}, goal: {lane: '17.0:1', s: 2.66}, length_m: 347.044, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: '5.0:-2', s: 73.562}, goal: {lane: '12.0:-1', s: 40.868}, length_m: 263.094, density: regular, scenario: null, seed: 1000017}
  - {start: {lane: '11.0:-1', s: 3.427}, goal: {lane: '1.0:2', s: 104.322}, length_m: 276.395, density: regular, scenario: null, seed: 1000018}
  - {start: {lane: '4.0:-2', s: 5.463}, goal: {lane: '6.0:1', s: 27.978}, length_m: 271.561, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: '12.0:-1', s: 33.199}, goal: {lane: '1.0:2', s: 35.657}, length_m: 279.544, density: regular, scenario: null, seed: 1000021}
  - {start: {lane: '5.0:-1', s: 68.216}, goal: {lane: '6.0:1', s: 62.31}, length_m: 270.578, density: regular, scenario: null, seed: 1000023}
  - {start: {lane: '6.0:1', s: 30.504}, goal: {lane: '5.0:-2', s: 63.113}, length_m: 312.768, density: regular, scenario: null, seed: 1000026}
  - {start: {lane: '8.0:1', s: 9.274}, goal: {lane: '6.0:1', s: 20.923}, length_m: 378.851, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: '21.0:-1', s: 16.303}, goal: {lane: '20.0:-1', s: 32.425}, length_m: 379.01, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: '22.0:-2', s: 1.925}, goal: {lane: '7.0:-2', s: 17.762}, length_m: 244.294, density: regular, scenario: null, seed: 1000031}
  - {start: {lane: '6.0:1', s: 7.68}, goal: {lane: '10.0:1', s: 84.314}, length_m: 372.824, density: regular, scenario: null, seed: 1000032}
  - {start: {lane: '5.0:-1', s: 26.933}, goal: {lane: '0.0:2', s: 12.083}, length_m: 396.758, density: regular, scenario: null, seed: 1000033}
