# Slider-crank: 4 links, 3 revolute + 1 prismatic joints -> M = 1.
name: slider-crank
mechanism:
  type: linkage
  ground: ground
  links: [ground, crank, rod, slider]
  joints:
    - {kind: revolute, links: [ground, crank], at: [0.0, 0.0]}
    - {kind: revolute, links: [crank, rod], at: [0.3, 0.4]}
    - {kind: revolute, links: [rod, slider], at: [1.2, 0.0]}
    - {kind: prismatic, links: [slider, ground], at: [1.2, 0.0], axis: [1.0, 0.0]}
