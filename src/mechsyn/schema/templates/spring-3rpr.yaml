# A spring 3-RPR platform: a triangular platform on three springs of non-zero free length, each from a
# base anchor A_i to a platform anchor B_i. SI units (m, kg, kg m^2, N/m, N s/m); angles in radians.
# Check it with `mechsyn validate NAME.yaml`; every field is in the spec reference (docs/spec.md).
name: NAME
mechanism:
  type: spring-3rpr
  base:
    anchors: [[0.0, 0.0], [2.0, 3.4641016], [4.0, 0.0]]   # A1, A2, A3 (m, world frame)
  platform:
    anchors: [[0.0, 0.0], [0.5, 0.8660254], [1.0, 0.0]]    # P1, P2, P3 (m, platform frame); spring i joins A_i to B_i
    mass: 1.0                                              # kg
    # inertia: 0.0833                                      # kg m^2 about the COM (default: a thin uniform plate)
    # com: [0.5, 0.2887]                                   # m, platform frame (default: the anchors' centroid)
  springs: {stiffness: 10.0, free_length: 4.0}             # N/m, m: one mapping for all three, or a list of three
  # springs:                                               # ... a list, one per leg, with optional damping (N s/m)
  #   - {stiffness: 10.0, free_length: 4.0, damping: 0.5}
  #   - {stiffness: 10.0, free_length: 4.0}
  #   - {stiffness: 10.0, free_length: 4.0}
  # loads:                                                 # optional constant loads (every analysis takes them)
  #   gravity: [0.0, -9.81]                                # m/s^2 in the mechanism plane: a vertical mechanism
  #   force: [0.0, -5.0]                                   # N, world frame: a payload
  #   point: [0.5, 0.2887]                                 # m, platform frame, where it acts (default: the COM)
  #   moment: 0.0                                          # N m, counter-clockwise
# analysis:                                                # optional settings of the analyses
#   equilibria: {starts: 200}                              # Newton starts of the first round (100..1,000,000)
#   simulation: {rtol: 1.0e-10, atol: 1.0e-12}             # integrator tolerances of simulate and control
# synthesis:                                               # optional: what `mechsyn synthesize` aims at
#   stable: [[1.5, -2.0, 0.0], [1.5, 3.0, 0.0]]            # target poses [x (m), y (m), phi (rad)]
#   vary: all                                              # springs | anchors | all
#   only: true                                             # no other stable equilibrium
