# The same four-bar loop with every pin on one line: a singular configuration.
# Gruebler still says 1, the closure Jacobian loses rank here and the numeric mobility is 2.
name: four-bar-flattened
mechanism:
  type: linkage
  ground: ground
  links: [ground, crank, coupler, rocker]
  joints:
    - {kind: revolute, links: [ground, crank], at: [0.0, 0.0]}
    - {kind: revolute, links: [crank, coupler], at: [1.0, 0.0]}
    - {kind: revolute, links: [coupler, rocker], at: [2.0, 0.0]}
    - {kind: revolute, links: [rocker, ground], at: [3.0, 0.0]}
