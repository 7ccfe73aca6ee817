# Stephenson six-bar: the two ternary links (ground and 'ternary') are not joined to each other.
# 6 links, 7 revolute joints -> M = 1.
name: stephenson-six-bar
mechanism:
  type: linkage
  ground: ground
  links: [ground, ternary, link1, link2, link3, link4]
  joints:
    - {kind: revolute, links: [ground, link1], at: [0.0, 0.0]}
    - {kind: revolute, links: [link1, ternary], at: [1.0, 3.0]}
    - {kind: revolute, links: [ground, link2], at: [4.0, 0.0]}
    - {kind: revolute, links: [link2, ternary], at: [3.5, 3.2]}
    - {kind: revolute, links: [ground, link3], at: [2.0, -3.0]}
    - {kind: revolute, links: [link3, link4], at: [6.0, 2.0]}
    - {kind: revolute, links: [link4, ternary], at: [2.5, 5.0]}
