name: testgrid
nodes:
  A: [0, 200]
  B: [80, 200]
  C: [190, 200]
  D: [0, 110]
  E: [80, 110]
  F: [190, 110]
  G: [0, 0]
  H: [80, 0]
  I: [190, 0]
  R: [80, -80]
roads:
  - {id: ab, from: A, to: B}
  - {id: bc, from: B, to: C}
  - {id: ad, from: A, to: D}
  - {id: be, from: B, to: E}
  - {id: cf, from: C, to: F}
  - {id: de, from: D, to: E}
  - {id: ef, from: E, to: F}
  - {id: dg, from: D, to: G}
  - {id: eh, from: E, to: H}
  - {id: fi, from: F, to: I, via: [[200, 55]]}
  - {id: gh, from: G, to: H}
  - {id: hi, from: H, to: I}
  - {id: hr, from: H, to: R}
  - {id: gr, from: G, to: R}
  - {id: ir, from: I, to: R}
junctions:
  - {node: R, type: roundabout}
