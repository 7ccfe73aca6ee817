# 3-RRR planar parallel mechanism to be made reactionless. SI units, angles in rad.
name: reactionless-3rrr
mechanism:
  type: 3rrr
  base:
    anchors: [[-0.5196152422706632, -0.3], [0.5196152422706632, -0.3], [0.0, 0.6]]   # O1, O2, O3 (m)
  platform:
    anchors: [[-0.1299038105676658, -0.075], [0.1299038105676658, -0.075], [0.0, 0.15]]  # O7, O8, O9 (platform frame, m)
    mass: 0.6
    inertia: 0.0135                           # kg m^2 = mass * r^2: mass concentrated at the three joints
  legs:                                       # one mapping for all legs, or a list of three
    proximal: {length: 0.4, mass: 0.5}        # O_i -> O_{i+3}; com (m from O_i) and inertia (kg m^2) optional: uniform bar
    distal:   {length: 0.4, mass: 0.5}        # O_{i+3} -> O_{i+6}
    elbow: 1                                  # +1 / -1 assembly branch
  home: {x: 0.0, y: 0.0, phi: 0.0}            # a pose the mechanism can reach (platform frame origin, rad)
balance:
  parallelogram: {m4: 0.6, a1: 10, a2: 2}     # free choices of the auxiliary-parallelogram design
  counterrotation: {gear_ratio: -1.0}         # rotor angular velocity = gear_ratio * geared link's
  trajectory: {from: [0.0, 0.0], to: [0.1, 0.05], phi: [0.0, 0.2], duration: 1.0}   # platform pose path
