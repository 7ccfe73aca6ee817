# One 2R leg with an auxiliary parallelogram (Fattah & Agrawal, Fig. 3 layout):
# link3 = O1 O4 (proximal), link2 = O4' O7 along the distal line, link1 = P1' O4' parallel to link3,
# link4 = O1 P1' parallel to link2. 5 links, 5 revolute joints -> M = 2 (the leg's two angles).
name: parallelogram-leg
mechanism:
  type: linkage
  ground: ground
  links: [ground, link1, link2, link3, link4]
  joints:
    - {kind: revolute, links: [ground, link3], at: [0.0, 0.0]}     # O1
    - {kind: revolute, links: [link3, link4], at: [0.0, 0.0]}      # O1 (link 4 pivots on link 3)
    - {kind: revolute, links: [link3, link2], at: [0.4, 0.0]}      # O4
    - {kind: revolute, links: [link2, link1], at: [0.6, -0.2]}     # O4' = O4 - 0.2 * b2 (distal extended)
    - {kind: revolute, links: [link1, link4], at: [0.2, -0.2]}     # P1' = O4' - link3 vector
