# Crank-rocker four-bar (Gruebler: 4 links, 4 revolute joints -> M = 1). Positions in m.
name: four-bar
mechanism:
  type: linkage
  ground: ground
  links: [ground, crank, coupler, rocker]
  joints:
    - {kind: revolute, links: [ground, crank], at: [0.0, 0.0]}
    - {kind: revolute, links: [crank, coupler], at: [1.0, 2.0]}
    - {kind: revolute, links: [coupler, rocker], at: [4.0, 2.5]}
    - {kind: revolute, links: [rocker, ground], at: [4.0, 0.0]}
