# A 3-RRR planar parallel mechanism to be made reactionless (`mechsyn balance`). SI units (m, kg, kg m^2);
# angles in radians. Check it with `mechsyn validate NAME.yaml`; every field is in docs/spec.md.
name: NAME
mechanism:
  type: 3rrr
  base:
    anchors: [[-0.5196152422706632, -0.3], [0.5196152422706632, -0.3], [0.0, 0.6]]   # O1, O2, O3 (m)
  platform:
    anchors: [[-0.1299038105676658, -0.075], [0.1299038105676658, -0.075], [0.0, 0.15]]  # O7, O8, O9 (m, platform frame)
    mass: 0.6                                  # kg
    inertia: 0.0135                            # kg m^2 about the COM (optional: a thin uniform plate)
  legs:                                        # one mapping for all legs, or a list of three
    proximal: {length: 0.4, mass: 0.5}         # O_i -> O_{i+3}; com (m from O_i) and inertia (kg m^2) optional
    distal:   {length: 0.4, mass: 0.5}         # O_{i+3} -> O_{i+6}
    elbow: 1                                   # +1 / -1: the assembly branch
  home: {x: 0.0, y: 0.0, phi: 0.0}             # a pose the mechanism reaches (platform frame origin m, phi rad)
balance:
  parallelogram: {m4: 0.6, a1: 10, a2: 2}      # the free choices of the auxiliary parallelograms
  counterrotation: {gear_ratio: -1.0}          # rotor angular velocity = gear_ratio x the geared link's
  trajectory: {from: [0.0, 0.0], to: [0.1, 0.05], phi: [0.0, 0.2], duration: 1.0}   # the verification motion
  # optimize:                                  # optional: `balance --optimize` bounds and objective
  #   objective: mass                          # mass | inertia | torque | pareto
