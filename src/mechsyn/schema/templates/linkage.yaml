# A general planar linkage for `mechsyn dof` (Gruebler-Kutzbach against the numeric rank). SI units: positions in m.
# Joints: revolute or prismatic (with an axis), or a gear pair (ratio, optional carrier). Every field is in
# docs/spec.md; check it with `mechsyn validate NAME.yaml`.
name: NAME
mechanism:
  type: linkage
  ground: ground
  links: [ground, crank, coupler, rocker]
  joints:
    - {kind: revolute, links: [ground, crank], at: [0.0, 0.0]}
    - {kind: revolute, links: [crank, coupler], at: [1.0, 2.0]}
    - {kind: revolute, links: [coupler, rocker], at: [4.0, 2.5]}
    - {kind: revolute, links: [rocker, ground], at: [4.0, 0.0]}
    # - {kind: prismatic, links: [slider, ground], at: [5.0, 0.0], axis: [1.0, 0.0]}
