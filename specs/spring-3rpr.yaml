# Planar platform on three compression springs (3-RPR). SI units, angles in rad.
name: spring-3rpr
mechanism:
  type: spring-3rpr
  base:
    anchors: [[0.0, 0.0], [2.0, 3.4641016], [4.0, 0.0]]   # A1, A2, A3 (m, world frame)
  platform:
    anchors: [[0.0, 0.0], [0.5, 0.8660254], [1.0, 0.0]]    # P1, P2, P3 (m, platform frame); leg i joins A_i to B_i
    mass: 1.0                                              # kg
    inertia: 0.0833333                                     # kg m^2 about the platform COM (optional: thin uniform plate)
    # com: [x, y]                                          # platform frame (optional: centroid of the anchors)
  springs: {stiffness: 10.0, free_length: 4.0}             # N/m, m; one mapping for all legs, or a list of three
