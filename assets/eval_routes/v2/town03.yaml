# Evaluation routes of town03 (format v2): generated once by
# `python -m covlm_mj.evaluation.routes town03 --min-junctions 4 --min-turns 2`; committed data, do not edit.
version: 2
town: town03
generator_seed: 1000000
selection:
  min_junctions: 4
  min_turns: 2
routes:
  - {start: {lane: 'ring_se:b0', s: 85.131}, goal: {lane: 'sq_w_s:b0', s: 1.535}, length_m: 385.323, density: regular, scenario: null, seed: 1000005}
  - {start: {lane: 'av_e_out:b0', s: 31.482}, goal: {lane: 'ring_se:f0', s: 11.347}, length_m: 328.851, density: regular, scenario: null, seed: 1000006}
  - {start: {lane: 'ring_nw:f0', s: 97.563}, goal: {lane: 'sq_e_n:b0', s: 10.235}, length_m: 392.594, density: regular, scenario: null, seed: 1000015}
  - {start: {lane: 'sq_n_w:f0', s: 10.592}, goal: {lane: 'ring_sw:b0', s: 39.694}, length_m: 304.562, density: regular, scenario: null, seed: 1000028}
  - {start: {lane: 'ring_sw:f0', s: 187.754}, goal: {lane: 'sq_e_s:b0', s: 33.675}, length_m: 346.608, density: regular, scenario: null, seed: 1000029}
  - {start: {lane: 'sq_w_s:f0', s: 32.55}, goal: {lane: 'ring_se:f0', s: 113.248}, length_m: 372.225, density: regular, scenario: null, seed: 1000035}
  - {start: {lane: 'ring_se:b0', s: 205.379}, goal: {lane: 'sq_n_e:f0', s: 20.408}, length_m: 250.095, density: regular, scenario: null, seed: 1000037}
  - {start: {lane: 'sq_e_s:b0', s: 14.699}, goal: {lane: 'ring_nw:b0', s: 30.447}, length_m: 299.932, density: regular, scenario: null, seed: 1000042}
  - {start: {lane: 'ring_sw:b0', s: 73.126}, goal: {lane: 'sq_e_n:b0', s: 5.386}, length_m: 376.049, density: regular, scenario: null, seed: 1000051}
  - {start: {lane: 'av_n_out:f1', s: 28.967}, goal: {lane: 'ring_se:b0', s: 71.255}, length_m: 348.855, density: regular, scenario: null, seed: 1000059}
  - {start: {lane: 'ring_nw:b0', s: 161.448}, goal: {lane: 'sq_s_w:f0', s: 8.814}, length_m: 282.432, density: regular, scenario: null, seed: 1000061}
  - {start: {lane: 'ring_ne:f0', s: 128.891}, goal: {lane: 'sq_w_s:b0', s: 40.988}, length_m: 366.89, density: regular, scenario: null, seed: 1000064}
  - {start: {lane: 'ring_nw:f0', s: 91.278}, goal: {lane: 'sq_w_n:f0', s: 30.679}, length_m: 360.342, density: regular, scenario: null, seed: 1000068}
  - {start: {lane: 'ring_nw:f0', s: 96.462}, goal: {lane: 'av_s_out:f1', s: 37.925}, length_m: 397.01, density: regular, scenario: null, seed: 1000070}
  - {start: {lane: 'av_e_in:f1', s: 15.83}, goal: {lane: 'sq_w_n:f0', s: 7.015}, length_m: 322.894, density: regular, scenario: null, seed: 1000071}
  - {start: {lane: 'ring_se:b0', s: 121.602}, goal: {lane: 'sq_w_n:f0', s: 50.791}, length_m: 389.384, density: regular, scenario: null, seed: 1000077}
  - {start: {lane: 'ring_se:b0', s: 188.237}, goal: {lane: 'sq_s_w:b0', s: 20.914}, length_m: 372.619, density: regular, scenario: null, seed: 1000079}
  - {start: {lane: 'sq_e_s:b0', s: 7.579}, goal: {lane: 'ring_nw:f0', s: 21.679}, length_m: 314.35, density: regular, scenario: null, seed: 1000092}
  - {start: {lane: 'ring_ne:f0', s: 138.708}, goal: {lane: 'sq_s_e:b0', s: 17.807}, length_m: 359.021, density: regular, scenario: null, seed: 1000096}
  - {start: {lane: 'ring_nw:b0', s: 175.097}, goal: {lane: 'sq_e_s:b0', s: 28.775}, length_m: 368.491, density: regular, scenario: null, seed: 1000112}
  - {start: {lane: 'ring_sw:b0', s: 176.976}, goal: {lane: 'sq_e_s:f0', s: 29.398}, length_m: 287.488, density: regular, scenario: null, seed: 1000115}
  - {start: {lane: 'av_w_in:b1', s: 27.67}, goal: {lane: 'sq_s_e:f0', s: 7.633}, length_m: 377.195, density: regular, scenario: null, seed: 1000133}
  - {start: {lane: 'ring_ne:f0', s: 192.597}, goal: {lane: 'sq_w_n:f0', s: 29.126}, length_m: 282.599, density: regular, scenario: null, seed: 1000137}
  - {start: {lane: 'ring_ne:f0', s: 162.835}, goal: {lane: 'av_e_out:f0', s: 15.525}, length_m: 359.719, density: regular, scenario: null, seed: 1000138}
  - {start: {lane: 'ring_sw:f0', s: 179.593}, goal: {lane: 'sq_s_e:f0', s: 15.345}, length_m: 347.345, density: regular, scenario: null, seed: 1000139}
  - {start: {lane: 'ring_ne:f0', s: 158.149}, goal: {lane: 'sq_n_e:f0', s: 33.758}, length_m: 296.55, density: regular, scenario: null, seed: 1000149}
  - {start: {lane: 'ring_sw:f0', s: 148.454}, goal: {lane: 'av_w_out:b0', s: 4.791}, length_m: 363.366, density: regular, scenario: null, seed: 1000150}
  - {start: {lane: 'ring_nw:f0', s: 110.267}, goal: {lane: 'sq_n_w:f0', s: 8.831}, length_m: 385.027, density: regular, scenario: null, seed: 1000152}
  - {start: {lane: 'sq_n_e:f0', s: 34.406}, goal: {lane: 'av_n_in:f0', s: 5.463}, length_m: 390.319, density: regular, scenario: null, seed: 1000169}
  - {start: {lane: 'sq_s_w:f0', s: 9.722}, goal: {lane: 'ring_sw:f0', s: 6.715}, length_m: 328.913, density: regular, scenario: null, seed: 1000171}
  - {start: {lane: 'sq_e_s:b0', s: 23.653}, goal: {lane: 'ring_nw:f0', s: 94.218}, length_m: 370.815, density: regular, scenario: null, seed: 1000177}
  - {start: {lane: 'sq_s_e:f0', s: 42.636}, goal: {lane: 'av_n_in:f1', s: 17.821}, length_m: 327.019, density: regular, scenario: null, seed: 1000194}
  - {start: {lane: 'av_w_out:f0', s: 3.413}, goal: {lane: 'ring_ne:b0', s: 40.911}, length_m: 345.288, density: regular, scenario: null, seed: 1000196}
  - {start: {lane: 'ring_se:b0', s: 184.996}, goal: {lane: 'sq_e_n:f0', s: 13.197}, length_m: 328.79, density: regular, scenario: null, seed: 1000199}
  - {start: {lane: 'ring_nw:b0', s: 198.525}, goal: {lane: 'sq_e_n:b0', s: 2.828}, length_m: 273.222, density: regular, scenario: null, seed: 1000201}
  - {start: {lane: 'sq_s_e:b0', s: 16.541}, goal: {lane: 'ring_nw:b0', s: 2.51}, length_m: 341.176, density: regular, scenario: null, seed: 1000205}
  - {start: {lane: 'ring_se:b0', s: 190.67}, goal: {lane: 'sq_e_n:f0', s: 9.006}, length_m: 318.925, density: regular, scenario: null, seed: 1000206}
  - {start: {lane: 'sq_w_s:b0', s: 43.623}, goal: {lane: 'ring_ne:f0', s: 44.955}, length_m: 372.605, density: regular, scenario: null, seed: 1000220}
  - {start: {lane: 'sq_n_e:f0', s: 39.68}, goal: {lane: 'av_n_in:f1', s: 5.018}, length_m: 382.6, density: regular, scenario: null, seed: 1000222}
  - {start: {lane: 'av_s_out:b0', s: 34.927}, goal: {lane: 'ring_nw:b0', s: 29.136}, length_m: 301.999, density: regular, scenario: null, seed: 1000224}
  - {start: {lane: 'sq_n_e:b0', s: 4.664}, goal: {lane: 'ring_nw:f0', s: 24.844}, length_m: 295.301, density: regular, scenario: null, seed: 1000247}
  - {start: {lane: 'sq_w_s:f0', s: 35.313}, goal: {lane: 'av_s_in:b1', s: 15.151}, length_m: 331.577, density: regular, scenario: null, seed: 1000252}
  - {start: {lane: 'ring_sw:b0', s: 204.574}, goal: {lane: 'av_n_out:b1', s: 40.844}, length_m: 305.943, density: regular, scenario: null, seed: 1000254}
  - {start: {lane: 'ring_sw:f0', s: 51.927}, goal: {lane: 'sq_s_e:b0', s: 15.638}, length_m: 393.375, density: regular, scenario: null, seed: 1000259}
  - {start: {lane: 'ring_sw:f0', s: 190.172}, goal: {lane: 'av_e_out:f0', s: 41.962}, length_m: 308.56, density: regular, scenario: null, seed: 1000265}
  - {start: {lane: 'sq_n_e:f0', s: 44.233}, goal: {lane: 'ring_ne:f0', s: 2.593}, length_m: 290.28, density: regular, scenario: null, seed: 1000298}
  - {start: {lane: 'sq_e_s:b0', s: 1.269}, goal: {lane: 'ring_sw:f0', s: 55.331}, length_m: 379.441, density: regular, scenario: null, seed: 1000312}
  - {start: {lane: 'av_s_out:b1', s: 3.648}, goal: {lane: 'ring_sw:f0', s: 27.005}, length_m: 371.119, density: regular, scenario: null, seed: 1000316}
  - {start: {lane: 'av_e_out:b0', s: 44.807}, goal: {lane: 'ring_nw:f0', s: 104.295}, length_m: 358.215, density: regular, scenario: null, seed: 1000318}
  - {start: {lane: 'ring_ne:f0', s: 184.212}, goal: {lane: 'sq_n_w:b0', s: 53.186}, length_m: 298.638, density: regular, scenario: null, seed: 1000321}
