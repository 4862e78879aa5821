# Evaluation routes of town03 (format v1): generated once by
# `python -m covlm_mj.evaluation.routes town03`; committed data, do not edit by hand.
version: 1
town: town03
generator_seed: 1000000
routes:
  - {start: {lane: 'sq_e_s:f0', s: 10.114}, goal: {lane: 'av_w_out:b0', s: 36.07}, length_m: 312.025, density: regular, scenario: null, seed: 1000000}
  - {start: {lane: 'av_s_out:b0', s: 43.903}, goal: {lane: 'av_n_out:b1', s: 12.281}, length_m: 202.249, density: regular, scenario: null, seed: 1000001}
  - {start: {lane: 'sq_e_n:b0', s: 41.389}, goal: {lane: 'ring_nw:b0', s: 37.789}, length_m: 211.142, density: regular, scenario: null, seed: 1000002}
  - {start: {lane: 'ring_nw:b0', s: 120.759}, goal: {lane: 'sq_s_e:b0', s: 32.627}, length_m: 355.657, density: regular, scenario: null, seed: 1000003}
  - {start: {lane: 'av_e_in:b0', s: 4.806}, goal: {lane: 'ring_nw:f0', s: 166.052}, length_m: 384.973, density: regular, scenario: null, seed: 1000004}
  - {start: {lane: 'ring_se:b0', s: 85.131}, goal: {lane: 'sq_w_s:b0', s: 1.535}, length_m: 385.323, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: 'av_e_out:f1', s: 31.482}, goal: {lane: 'av_n_in:f0', s: 5.364}, length_m: 361.002, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: 'ring_ne:b0', s: 201.874}, goal: {lane: 'sq_e_n:f0', s: 24.92}, length_m: 197.393, density: regular, scenario: null, seed: 1000007}
  - {start: {lane: 'ring_ne:b0', s: 160.859}, goal: {lane: 'av_w_out:b1', s: 49.877}, length_m: 332.389, density: regular, scenario: null, seed: 1000008}
  - {start: {lane: 'sq_w_s:b0', s: 27.326}, goal: {lane: 'av_n_out:b0', s: 48.667}, length_m: 328.981, density: regular, scenario: null, seed: 1000009}
  - {start: {lane: 'ring_sw:b0', s: 101.763}, goal: {lane: 'sq_s_e:b0', s: 12.824}, length_m: 214.386, density: regular, scenario: null, seed: 1000010}
  - {start: {lane: 'av_w_in:f0', s: 18.491}, goal: {lane: 'sq_w_n:b0', s: 54.493}, length_m: 290.272, density: regular, scenario: null, seed: 1000011}
  - {start: {lane: 'ring_se:b0', s: 184.617}, goal: {lane: 'ring_ne:b0', s: 143.584}, length_m: 197.254, density: regular, scenario: null, seed: 1000012}
  - {start: {lane: 'av_s_out:f0', s: 15.467}, goal: {lane: 'av_w_out:f0', s: 32.151}, length_m: 308.683, density: regular, scenario: null, seed: 1000013}
  - {start: {lane: 'sq_s_e:f0', s: 38.599}, goal: {lane: 'ring_nw:f0', s: 75.525}, length_m: 324.45, density: regular, scenario: null, seed: 1000014}
  - {start: {lane: 'ring_nw:f0', s: 97.563}, goal: {lane: 'sq_e_n:b0', s: 10.235}, length_m: 392.594, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: 'ring_nw:f0', s: 75.725}, goal: {lane: 'av_w_in:f1', s: 6.308}, length_m: 370.051, density: regular, scenario: null, seed: 1000016}
  - {start: {lane: 'av_n_in:b1', s: 22.784}, goal: {lane: 'av_e_in:b0', s: 27.274}, length_m: 189.934, density: regular, scenario: null, seed: 1000017}
  - {start: {lane: 'ring_nw:b0', s: 35.789}, goal: {lane: 'av_w_out:f0', s: 49.044}, length_m: 249.057, density: regular, scenario: null, seed: 1000018}
  - {start: {lane: 'av_n_out:f1', s: 12.069}, goal: {lane: 'ring_nw:f0', s: 45.029}, length_m: 303.385, density: regular, scenario: null, seed: 1000019}
  - {start: {lane: 'av_s_out:b0', s: 17.674}, goal: {lane: 'av_e_out:f0', s: 22.116}, length_m: 214.012, density: regular, scenario: null, seed: 1000020}
  - {start: {lane: 'ring_nw:b0', s: 149.675}, goal: {lane: 'sq_n_e:f0', s: 18.221}, length_m: 321.393, density: regular, scenario: null, seed: 1000021}
  - {start: {lane: 'av_s_out:f0', s: 13.304}, goal: {lane: 'sq_w_s:b0', s: 42.455}, length_m: 384.551, density: regular, scenario: null, seed: 1000022}
  - {start: {lane: 'av_n_out:b1', s: 31.855}, goal: {lane: 'av_e_out:b1', s: 37.283}, length_m: 293.183, density: regular, scenario: null, seed: 1000023}
  - {start: {lane: 'av_s_out:f1', s: 28.083}, goal: {lane: 'ring_nw:f0', s: 96.204}, length_m: 365.766, density: regular, scenario: null, seed: 1000024}
  - {start: {lane: 'ring_se:f0', s: 121.845}, goal: {lane: 'ring_sw:f0', s: 67.381}, length_m: 178.325, density: regular, scenario: null, seed: 1000025}
  - {start: {lane: 'sq_e_n:b0', s: 18.452}, goal: {lane: 'av_s_in:f0', s: 22.873}, length_m: 253.686, density: regular, scenario: null, seed: 1000026}
  - {start: {lane: 'sq_s_w:f0', s: 38.973}, goal: {lane: 'sq_e_n:f0', s: 27.437}, length_m: 342.032, density: regular, scenario: null, seed: 1000027}
  - {start: {lane: 'sq_n_w:f0', s: 10.592}, goal: {lane: 'ring_sw:b0', s: 39.694}, length_m: 304.562, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: 'ring_sw:f0', s: 187.754}, goal: {lane: 'sq_e_s:b0', s: 33.675}, length_m: 346.608, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: 'av_n_out:b1', s: 2.315}, goal: {lane: 'ring_nw:b0', s: 111.855}, length_m: 185.859, density: regular, scenario: null, seed: 1000030}
  - {start: {lane: 'ring_sw:b0', s: 22.078}, goal: {lane: 'ring_se:b0', s: 150.73}, length_m: 366.939, density: regular, scenario: null, seed: 1000031}
  - {start: {lane: 'sq_e_s:f0', s: 4.646}, goal: {lane: 'av_w_out:b1', s: 39.456}, length_m: 324.379, density: regular, scenario: null, seed: 1000032}
  - {start: {lane: 'av_n_in:f1', s: 7.93}, goal: {lane: 'av_w_in:f0', s: 34.564}, length_m: 311.351, density: regular, scenario: null, seed: 1000033}
  - {start: {lane: 'ring_se:b0', s: 126.331}, goal: {lane: 'av_n_in:b0', s: 30.305}, length_m: 291.365, density: regular, scenario: null, seed: 1000034}
  - {start: {lane: 'sq_w_s:f0', s: 32.55}, goal: {lane: 'ring_se:f0', s: 113.248}, length_m: 372.225, density: regular, scenario: null, seed: 1000035}
  - {start: {lane: 'ring_nw:f0', s: 22.413}, goal: {lane: 'sq_n_w:b0', s: 1.866}, length_m: 267.875, density: regular, scenario: null, seed: 1000036}
  - {start: {lane: 'ring_se:b0', s: 205.379}, goal: {lane: 'sq_n_e:f0', s: 20.408}, length_m: 250.095, density: regular, scenario: null, seed: 1000037}
  - {start: {lane: 'ring_nw:f0', s: 76.29}, goal: {lane: 'sq_e_s:f0', s: 11.034}, length_m: 376.811, density: regular, scenario: null, seed: 1000038}
  - {start: {lane: 'av_w_out:b1', s: 44.713}, goal: {lane: 'sq_s_w:f0', s: 24.157}, length_m: 364.587, density: regular, scenario: null, seed: 1000039}
  - {start: {lane: 'ring_se:f0', s: 193.225}, goal: {lane: 'sq_e_s:b0', s: 45.752}, length_m: 211.972, density: regular, scenario: null, seed: 1000040}
  - {start: {lane: 'sq_n_w:f0', s: 43.019}, goal: {lane: 'av_w_out:b0', s: 1.375}, length_m: 161.121, density: regular, scenario: null, seed: 1000041}
  - {start: {lane: 'sq_e_s:b0', s: 14.699}, goal: {lane: 'ring_nw:b0', s: 30.447}, length_m: 299.932, density: regular, scenario: null, seed: 1000042}
  - {start: {lane: 'ring_ne:f0', s: 37.346}, goal: {lane: 'ring_se:f0', s: 110.967}, length_m: 306.41, density: regular, scenario: null, seed: 1000043}
  - {start: {lane: 'ring_nw:f0', s: 78.943}, goal: {lane: 'av_e_in:f0', s: 10.587}, length_m: 355.168, density: regular, scenario: null, seed: 1000044}
  - {start: {lane: 'sq_s_w:b0', s: 30.461}, goal: {lane: 'ring_se:b0', s: 151.857}, length_m: 265.115, density: regular, scenario: null, seed: 1000045}
  - {start: {lane: 'ring_sw:f0', s: 78.459}, goal: {lane: 'ring_nw:f0', s: 16.557}, length_m: 170.887, density: regular, scenario: null, seed: 1000046}
  - {start: {lane: 'av_e_out:f1', s: 0.189}, goal: {lane: 'ring_se:f0', s: 108.447}, length_m: 173.114, density: regular, scenario: null, seed: 1000047}
  - {start: {lane: 'av_w_in:f0', s: 19.218}, goal: {lane: 'ring_nw:b0', s: 130.633}, length_m: 369.334, density: regular, scenario: null, seed: 1000048}
  - {start: {lane: 'av_e_in:b0', s: 4.53}, goal: {lane: 'sq_e_s:b0', s: 22.291}, length_m: 272.031, density: regular, scenario: null, seed: 1000049}
