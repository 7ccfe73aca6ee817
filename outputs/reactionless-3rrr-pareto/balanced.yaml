name: reactionless-3rrr
mechanism:
  type: 3rrr
  base:
    anchors:
    - - -0.5196152422706632
      - -0.3
    - - 0.5196152422706632
      - -0.3
    - - 0.0
      - 0.6
  platform:
    anchors:
    - - -0.1299038105676658
      - -0.075
    - - 0.1299038105676658
      - -0.075
    - - 0.0
      - 0.15
    mass: 0.6
    inertia: 0.0135
  legs:
    proximal:
      length: 0.4
      mass: 0.5
    distal:
      length: 0.4
      mass: 0.5
    elbow: 1
  home:
    x: 0.0
    y: 0.0
    phi: 0.0
balance:
  parallelogram:
    m4: 1.2792043411574026
    a1: 19.99999999999998
    a2: 19.9999999999999
  counterrotation:
    gear_ratio: -1.0
  trajectory:
    from:
    - 0.0
    - 0.0
    to:
    - 0.1
    - 0.05
    path: spline
    phi:
    - 0.0
    - 0.2
    duration: 1.0
