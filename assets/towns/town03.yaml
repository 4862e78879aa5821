# town03 ("unseen"): a CARLA-Town03-like downtown of 300 m x 300 m. A roundabout at the centre, four
# two-lane-each-way avenues, a square ring of streets crossing them at 4-way junctions, an outer ring of
# curved roads meeting the avenues at T-junctions, and a construction zone narrowing the east avenue.
name: town03
description: Downtown with a roundabout, two-lane avenues, curved outer roads and a construction zone.
seed: 3
lane_width: 3.5
sidewalk_width: 3.0
nodes:
  R: [150, 150]
  WA: [75, 150]
  EA: [225, 150]
  NA: [150, 225]
  SA: [150, 75]
  W: [0, 150]
  E: [300, 150]
  N: [150, 300]
  S: [150, 0]
  CNE: [225, 225]
  CNW: [75, 225]
  CSW: [75, 75]
  CSE: [225, 75]
junctions:
  - {node: R, type: roundabout, radius: 16}
roads:
  # avenues, two lanes each way
  - {id: av_w_out, from: W, to: WA, lanes: [2, 2], speed_limit_kmh: 40}
  - {id: av_w_in, from: WA, to: R, lanes: [2, 2], speed_limit_kmh: 40}
  - {id: av_e_in, from: R, to: EA, lanes: [2, 2], speed_limit_kmh: 40}
  - {id: av_e_out, from: EA, to: E, lanes: [2, 2], speed_limit_kmh: 40}
  - {id: av_n_out, from: N, to: NA, lanes: [2, 2], speed_limit_kmh: 40}
  - {id: av_n_in, from: NA, to: R, lanes: [2, 2], speed_limit_kmh: 40}
  - {id: av_s_in, from: R, to: SA, lanes: [2, 2], speed_limit_kmh: 40}
  - {id: av_s_out, from: SA, to: S, lanes: [2, 2], speed_limit_kmh: 40}
  # the square ring of streets
  - {id: sq_n_e, from: NA, to: CNE}
  - {id: sq_e_n, from: CNE, to: EA}
  - {id: sq_e_s, from: EA, to: CSE}
  - {id: sq_s_e, from: CSE, to: SA}
  - {id: sq_s_w, from: SA, to: CSW}
  - {id: sq_w_s, from: CSW, to: WA}
  - {id: sq_w_n, from: WA, to: CNW}
  - {id: sq_n_w, from: CNW, to: NA}
  # the outer ring: four curved roads on a 150 m circle
  - {id: ring_nw, from: W, to: N, via: [[2.3, 176.0], [9.0, 201.3], [20.1, 225.0], [35.1, 246.4], [53.6, 264.9], [75.0, 279.9], [98.7, 291.0], [124.0, 297.7]]}
  - {id: ring_ne, from: N, to: E, via: [[176.0, 297.7], [201.3, 291.0], [225.0, 279.9], [246.4, 264.9], [264.9, 246.4], [279.9, 225.0], [291.0, 201.3], [297.7, 176.0]]}
  - {id: ring_se, from: E, to: S, via: [[297.7, 124.0], [291.0, 98.7], [279.9, 75.0], [264.9, 53.6], [246.4, 35.1], [225.0, 20.1], [201.3, 9.0], [176.0, 2.3]]}
  - {id: ring_sw, from: S, to: W, via: [[124.0, 2.3], [98.7, 9.0], [75.0, 20.1], [53.6, 35.1], [35.1, 53.6], [20.1, 75.0], [9.0, 98.7], [2.3, 124.0]]}
construction_zones:
  - {road: av_e_out, start: 18, end: 48, intrusion: 1.2, direction: forward}
crosswalks:
  - {road: av_w_in, s: 3}
  - {road: av_e_in, s: -3}
  - {road: av_n_in, s: 3}
  - {road: av_s_in, s: -3}
  - {road: av_w_out, s: -3}
  - {road: av_e_out, s: 3}
  - {road: av_n_out, s: -3}
  - {road: av_s_out, s: 3}
building_rows:
  # downtown towers in the four inner quadrants (kept clear of the roundabout)
  - {start: [176, 217], end: [213, 217], depth: 16, width: [14, 20], height: [25, 45], gap: 4, kind: tower}
  - {start: [217, 199], end: [217, 176], depth: 16, width: [14, 20], height: [25, 45], gap: 4, kind: tower}
  - {start: [87, 217], end: [124, 217], depth: 16, width: [14, 20], height: [20, 40], gap: 4, kind: office}
  - {start: [83, 176], end: [83, 199], depth: 16, width: [14, 20], height: [20, 40], gap: 4, kind: office}
  - {start: [124, 83], end: [87, 83], depth: 16, width: [14, 20], height: [20, 40], gap: 4, kind: office}
  - {start: [83, 101], end: [83, 124], depth: 16, width: [14, 20], height: [20, 40], gap: 4, kind: office}
  - {start: [213, 83], end: [176, 83], depth: 16, width: [14, 20], height: [25, 45], gap: 4, kind: tower}
  - {start: [217, 124], end: [217, 101], depth: 16, width: [14, 20], height: [25, 45], gap: 4, kind: tower}
  # shops and offices between the square ring and the outer ring
  - {start: [220, 232], end: [160, 232], depth: 12, width: [10, 16], height: [8, 16], kind: shop}
  - {start: [140, 232], end: [80, 232], depth: 12, width: [10, 16], height: [8, 16], kind: shop}
  - {start: [232, 160], end: [232, 220], depth: 12, width: [10, 16], height: [8, 16], kind: office}
  - {start: [232, 80], end: [232, 140], depth: 12, width: [10, 16], height: [8, 16], kind: office}
  - {start: [80, 68], end: [140, 68], depth: 12, width: [10, 16], height: [8, 16], kind: shop}
  - {start: [160, 68], end: [220, 68], depth: 12, width: [10, 16], height: [8, 16], kind: shop}
  - {start: [68, 220], end: [68, 160], depth: 12, width: [10, 16], height: [8, 16], kind: house}
  - {start: [68, 140], end: [68, 80], depth: 12, width: [10, 16], height: [8, 16], kind: house}
parks:
  - {polygon: [[22, 162], [52, 162], [52, 212], [32, 212]], trees: 14}
  - {polygon: [[22, 138], [52, 138], [52, 88], [32, 88]], trees: 14}
  - {polygon: [[160, 245], [215, 245], [205, 272], [165, 280]], trees: 12}
  - {polygon: [[85, 28], [140, 28], [140, 55], [85, 55]], trees: 12}
tree_rows:
  - {start: [140.5, 240], end: [140.5, 288], spacing: 12}
  - {start: [159.5, 240], end: [159.5, 288], spacing: 12}
  - {start: [140.5, 12], end: [140.5, 60], spacing: 12}
  - {start: [159.5, 12], end: [159.5, 60], spacing: 12}
street_lights:
  - {road: av_w_out, spacing: 25}
  - {road: av_e_in, spacing: 25}
  - {road: av_n_out, spacing: 25}
  - {road: av_s_in, spacing: 25}
  - {road: sq_n_e, spacing: 30}
  - {road: sq_s_w, spacing: 30}
  - {road: ring_nw, spacing: 35}
  - {road: ring_se, spacing: 35}
props:
  - {type: cone, at: [240, 160.5]}
  - {type: barrier, at: [82, 241], yaw: 0}
  - {type: pole, at: [141, 141]}
