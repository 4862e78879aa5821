# Evaluation routes of carla_town02 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes carla_town02 --min-junctions 3 --min-turns 2 --split validation`; committed data, do not edit.
version: 2
town: carla_town02
generator_seed: 2000000
selection:
  min_junctions: 3
  min_turns: 2
routes:
  - {start: {lane: '6.0:-1', s: 9.451}, goal: {lane: '4.0:1', s: 28.227}, length_m: 302.7, density: regular, scenario: null, seed: 2000000}
  - {start: {lane: '13.0:1', s: 11.434}, goal: {lane: '5.0:-1', s: 64.245}, length_m: 360.984, density: regular, scenario: null, seed: 2000001}
  - {start: {lane: '10.0:-1', s: 29.997}, goal: {lane: '7.0:-1', s: 26.229}, length_m: 390.875, density: regular, scenario: null, seed: 2000002}
  - {start: {lane: '16.0:1', s: 7.52}, goal: {lane: '19.0:-1', s: 107.82}, length_m: 359.937, density: regular, scenario: null, seed: 2000004}
  - {start: {lane: '18.0:-1', s: 19.796}, goal: {lane: '1.0:-1', s: 8.973}, length_m: 195.711, density: regular, scenario: null, seed: 2000005}
  - {start: {lane: '11.0:-1', s: 43.114}, goal: {lane: '12.0:-1', s: 23.293}, length_m: 338.66, density: regular, scenario: null, seed: 2000006}
  - {start: {lane: '2.0:-1', s: 0.911}, goal: {lane: '14.0:1', s: 10.603}, length_m: 321.957, density: regular, scenario: null, seed: 2000008}
  - {start: {lane: '11.0:-1', s: 23.929}, goal: {lane: '10.0:1', s: 4.773}, length_m: 242.242, density: regular, scenario: null, seed: 2000010}
  - {start: {lane: '3.0:-1', s: 4.92}, goal: {lane: '11.0:-1', s: 38.254}, length_m: 223.125, density: regular, scenario: null, seed: 2000012}
  - {start: {lane: '4.0:1', s: 8.181}, goal: {lane: '11.0:1', s: 51.646}, length_m: 318.412, density: regular, scenario: null, seed: 2000014}
  - {start: {lane: '9.0:-1', s: 19.173}, goal: {lane: '0.0:-1', s: 35.1}, length_m: 308.815, density: regular, scenario: null, seed: 2000015}
  - {start: {lane: '19.0:-1', s: 76.918}, goal: {lane: '5.0:1', s: 66.018}, length_m: 304.639, density: regular, scenario: null, seed: 2000016}
  - {start: {lane: '1.0:1', s: 40.172}, goal: {lane: '10.0:1', s: 34.154}, length_m: 256.664, density: regular, scenario: null, seed: 2000018}
  - {start: {lane: '4.0:-1', s: 19.395}, goal: {lane: '0.0:1', s: 11.53}, length_m: 352.637, density: regular, scenario: null, seed: 2000019}
  - {start: {lane: '12.0:1', s: 147.974}, goal: {lane: '15.0:-1', s: 13.899}, length_m: 332.697, density: regular, scenario: null, seed: 2000020}
  - {start: {lane: '19.0:1', s: 92.126}, goal: {lane: '1.0:-1', s: 3.331}, length_m: 208.914, density: regular, scenario: null, seed: 2000021}
  - {start: {lane: '0.0:-1', s: 37.568}, goal: {lane: '17.0:1', s: 4.68}, length_m: 361.801, density: regular, scenario: null, seed: 2000024}
  - {start: {lane: '3.0:-1', s: 0.541}, goal: {lane: '9.0:-1', s: 29.144}, length_m: 217.248, density: regular, scenario: null, seed: 2000025}
  - {start: {lane: '9.0:-1', s: 10.072}, goal: {lane: '1.0:-1', s: 10.013}, length_m: 182.972, density: regular, scenario: null, seed: 2000026}
  - {start: {lane: '7.0:1', s: 9.326}, goal: {lane: '11.0:1', s: 12.468}, length_m: 307.008, density: regular, scenario: null, seed: 2000027}
  - {start: {lane: '4.0:-1', s: 12.398}, goal: {lane: '9.0:-1', s: 11.448}, length_m: 180.318, density: regular, scenario: null, seed: 2000028}
  - {start: {lane: '19.0:1', s: 11.427}, goal: {lane: '12.0:1', s: 11.296}, length_m: 374.153, density: regular, scenario: null, seed: 2000030}
  - {start: {lane: '11.0:1', s: 29.751}, goal: {lane: '0.0:1', s: 23.182}, length_m: 271.934, density: regular, scenario: null, seed: 2000031}
  - {start: {lane: '12.0:-1', s: 151.457}, goal: {lane: '0.0:-1', s: 56.38}, length_m: 378.304, density: regular, scenario: null, seed: 2000032}
  - {start: {lane: '1.0:1', s: 53.641}, goal: {lane: '10.0:1', s: 11.257}, length_m: 220.298, density: regular, scenario: null, seed: 2000033}
  - {start: {lane: '0.0:1', s: 43.484}, goal: {lane: '10.0:1', s: 28.266}, length_m: 298.19, density: regular, scenario: null, seed: 2000037}
  - {start: {lane: '0.0:1', s: 7.175}, goal: {lane: '10.0:1', s: 25.68}, length_m: 331.913, density: regular, scenario: null, seed: 2000043}
  - {start: {lane: '11.0:-1', s: 25.067}, goal: {lane: '8.0:1', s: 25.243}, length_m: 345.506, density: regular, scenario: null, seed: 2000045}
  - {start: {lane: '5.0:1', s: 30.44}, goal: {lane: '10.0:-1', s: 5.738}, length_m: 339.99, density: regular, scenario: null, seed: 2000047}
  - {start: {lane: '12.0:-1', s: 115.384}, goal: {lane: '11.0:1', s: 30.343}, length_m: 285.247, density: regular, scenario: null, seed: 2000049}
  - {start: {lane: '0.0:1', s: 79.18}, goal: {lane: '12.0:1', s: 21.865}, length_m: 340.618, density: regular, scenario: null, seed: 2000050}
  - {start: {lane: '7.0:1', s: 7.598}, goal: {lane: '5.0:-1', s: 23.585}, length_m: 276.33, density: regular, scenario: null, seed: 2000052}
  - {start: {lane: '12.0:1', s: 147.903}, goal: {lane: '18.0:1', s: 3.761}, length_m: 373.075, density: regular, scenario: null, seed: 2000056}
  - {start: {lane: '18.0:1', s: 20.387}, goal: {lane: '9.0:1', s: 1.561}, length_m: 266.188, density: regular, scenario: null, seed: 2000057}
  - {start: {lane: '8.0:-1', s: 5.599}, goal: {lane: '14.0:-1', s: 21.09}, length_m: 248.008, density: regular, scenario: null, seed: 2000058}
  - {start: {lane: '17.0:-1', s: 2.479}, goal: {lane: '1.0:-1', s: 61.57}, length_m: 370.022, density: regular, scenario: null, seed: 2000059}
  - {start: {lane: '7.0:1', s: 19.302}, goal: {lane: '8.0:1', s: 4.759}, length_m: 240.329, density: regular, scenario: null, seed: 2000060}
  - {start: {lane: '19.0:1', s: 59.111}, goal: {lane: '12.0:1', s: 52.093}, length_m: 367.266, density: regular, scenario: null, seed: 2000061}
  - {start: {lane: '19.0:-1', s: 106.377}, goal: {lane: '9.0:1', s: 29.72}, length_m: 243.247, density: regular, scenario: null, seed: 2000062}
  - {start: {lane: '10.0:-1', s: 12.703}, goal: {lane: '16.0:-1', s: 1.536}, length_m: 286.317, density: regular, scenario: null, seed: 2000064}
  - {start: {lane: '15.0:1', s: 39.478}, goal: {lane: '2.0:1', s: 4.585}, length_m: 333.46, density: regular, scenario: null, seed: 2000065}
  - {start: {lane: '14.0:1', s: 8.978}, goal: {lane: '5.0:-1', s: 37.184}, length_m: 256.078, density: regular, scenario: null, seed: 2000066}
  - {start: {lane: '19.0:-1', s: 51.921}, goal: {lane: '5.0:1', s: 58.03}, length_m: 321.648, density: regular, scenario: null, seed: 2000069}
  - {start: {lane: '5.0:-1', s: 48.146}, goal: {lane: '19.0:1', s: 79.847}, length_m: 277.006, density: regular, scenario: null, seed: 2000070}
  - {start: {lane: '12.0:1', s: 49.184}, goal: {lane: '11.0:-1', s: 4.299}, length_m: 321.6, density: regular, scenario: null, seed: 2000074}
  - {start: {lane: '5.0:1', s: 42.386}, goal: {lane: '0.0:-1', s: 41.785}, length_m: 240.508, density: regular, scenario: null, seed: 2000075}
  - {start: {lane: '14.0:1', s: 2.483}, goal: {lane: '8.0:-1', s: 23.027}, length_m: 207.65, density: regular, scenario: null, seed: 2000076}
  - {start: {lane: '14.0:-1', s: 21.165}, goal: {lane: '5.0:-1', s: 8.257}, length_m: 265.35, density: regular, scenario: null, seed: 2000080}
  - {start: {lane: '8.0:-1', s: 14.29}, goal: {lane: '11.0:-1', s: 55.863}, length_m: 210.247, density: regular, scenario: null, seed: 2000081}
  - {start: {lane: '1.0:1', s: 47.491}, goal: {lane: '19.0:1', s: 12.815}, length_m: 339.195, density: regular, scenario: null, seed: 2000082}
