# Overconstrained: a parallelogram with a third parallel crank (5 links, 6 revolute joints).
# Gruebler gives 0, yet the linkage moves (numeric mobility 1): the redundant constraint shows.
name: double-parallelogram
mechanism:
  type: linkage
  ground: ground
  links: [ground, crank1, crank2, crank3, coupler]
  joints:
    - {kind: revolute, links: [ground, crank1], at: [0.0, 0.0]}
    - {kind: revolute, links: [ground, crank2], at: [1.0, 0.0]}
    - {kind: revolute, links: [ground, crank3], at: [2.0, 0.0]}
    - {kind: revolute, links: [crank1, coupler], at: [0.3, 1.0]}
    - {kind: revolute, links: [crank2, coupler], at: [1.3, 1.0]}
    - {kind: revolute, links: [crank3, coupler], at: [2.3, 1.0]}
