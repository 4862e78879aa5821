# town02 ("seen"): a compact CARLA-Town02-like grid of about 200 m x 200 m. One lane each way,
# T-junctions (B, D, F, H, J, K), one 4-way junction (E), rounded corners, parks, houses and shops.
name: town02
description: Compact residential grid, one lane each way, six T-junctions and a 4-way junction.
seed: 2
lane_width: 3.5
sidewalk_width: 2.5
nodes:
  A: [0, 200]
  B: [90, 200]
  C: [200, 200]
  D: [0, 110]
  E: [90, 110]
  J: [145, 110]
  F: [200, 110]
  G: [0, 0]
  H: [90, 0]
  K: [145, 0]
  I: [200, 0]
roads:
  - {id: ab, from: A, to: B}
  - {id: bc, from: B, to: C}
  - {id: ad, from: A, to: D}
  - {id: be, from: B, to: E}
  - {id: cf, from: C, to: F}
  - {id: de, from: D, to: E}
  - {id: ej, from: E, to: J}
  - {id: jf, from: J, to: F}
  - {id: dg, from: D, to: G}
  - {id: eh, from: E, to: H}
  - {id: jk, from: J, to: K}
  - {id: fi, from: F, to: I}
  - {id: gh, from: G, to: H}
  - {id: hk, from: H, to: K}
  - {id: ki, from: K, to: I}
crosswalks:
  - {road: be, s: -2.5}
  - {road: de, s: -2.5}
  - {road: ej, s: 2.5}
  - {road: eh, s: 2.5}
  - {road: jk, s: 2.5}
  - {road: ab, s: -2.5}
  - {road: gh, s: -2.5}
building_rows:
  # south-west block: houses round a small green
  - {start: [8, 103], end: [82, 103], depth: 12, kind: house}
  - {start: [82, 7], end: [8, 7], depth: 12, kind: house}
  - {start: [7, 21], end: [7, 89], depth: 12, kind: house}
  - {start: [83, 89], end: [83, 21], depth: 12, kind: house}
  # south-east block: shops
  - {start: [153, 103], end: [192, 103], depth: 12, width: [10, 16], height: [6, 10], kind: shop}
  - {start: [192, 7], end: [153, 7], depth: 12, width: [10, 16], height: [6, 10], kind: shop}
  - {start: [152, 21], end: [152, 89], depth: 10, width: [10, 16], height: [6, 10], kind: shop}
  - {start: [193, 89], end: [193, 21], depth: 10, width: [10, 16], height: [6, 10], kind: shop}
  # north-west block: houses
  - {start: [8, 193], end: [82, 193], depth: 12, kind: house}
  - {start: [82, 117], end: [8, 117], depth: 12, kind: house}
  - {start: [7, 131], end: [7, 179], depth: 12, kind: house}
  - {start: [83, 179], end: [83, 131], depth: 12, kind: house}
  # north-east block: shops beside the park
  - {start: [146, 193], end: [192, 193], depth: 12, width: [10, 16], height: [6, 11], kind: shop}
  - {start: [192, 117], end: [146, 117], depth: 12, width: [10, 16], height: [6, 11], kind: shop}
  - {start: [193, 179], end: [193, 131], depth: 12, width: [10, 16], height: [6, 11], kind: shop}
  # outside the outer road
  - {start: [195, 207], end: [5, 207], depth: 12, kind: house}
  - {start: [5, -7], end: [195, -7], depth: 12, kind: house}
  - {start: [-7, 195], end: [-7, 5], depth: 12, kind: house}
  - {start: [207, 5], end: [207, 195], depth: 12, kind: shop, width: [10, 16], height: [6, 10]}
parks:
  - {polygon: [[98, 8], [137, 8], [137, 102], [98, 102]], trees: 24}
  - {polygon: [[98, 118], [139, 118], [139, 192], [98, 192]], trees: 20}
  - {polygon: [[22, 22], [68, 22], [68, 88], [22, 88]], trees: 10}
  - {polygon: [[22, 132], [68, 132], [68, 178], [22, 178]], trees: 8}
tree_rows:
  - {start: [100, 105], end: [136, 105], spacing: 9}
  - {start: [100, 115], end: [136, 115], spacing: 9}
street_lights:
  - {road: ab, spacing: 30}
  - {road: gh, spacing: 30}
  - {road: de, spacing: 30}
  - {road: ej, spacing: 25}
  - {road: be, spacing: 30}
  - {road: fi, spacing: 30}
props:
  - {type: pole, at: [97, 117]}
  - {type: pole, at: [83, 103]}
  - {type: pole, at: [152, 104]}
