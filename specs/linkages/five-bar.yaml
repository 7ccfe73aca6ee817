# Planar five-bar (5 links, 5 revolute joints -> M = 2).
name: five-bar
mechanism:
  type: linkage
  ground: ground
  links: [ground, left, left-coupler, right-coupler, right]
  joints:
    - {kind: revolute, links: [ground, left], at: [0.0, 0.0]}
    - {kind: revolute, links: [left, left-coupler], at: [1.0, 2.0]}
    - {kind: revolute, links: [left-coupler, right-coupler], at: [2.5, 3.0]}
    - {kind: revolute, links: [right-coupler, right], at: [4.5, 1.5]}
    - {kind: revolute, links: [right, ground], at: [4.0, 0.0]}
