# Forward jump (thesis chapter 5): arms free, dt 0.01 s, 0.9 s in total, length 0.30 m, height 0.10 m.
# Contact timings are fixed by hand to match a ballistic flight: a 0.10 m rise of the feet takes
# sqrt(2 h / g) = 0.143 s, so the flight lasts 0.29 s (rounded to the time step).
id: jump_forward
chapter: 5
motion: jump
reduction: arms_free
dt: 0.01
jump:
  length: 0.30       # (m) forward displacement of the feet
  height: 0.10       # (m) apex height of the feet above the ground
phases:              # in order; `contacts`: feet in contact; `impulse`: touchdown impact
  - {name: initial, duration: 0.10, contacts: [left, right]}
  - {name: descent, duration: 0.15, contacts: [left, right]}
  - {name: take_off, duration: 0.10, contacts: [left, right]}
  - {name: flight, duration: 0.29, contacts: []}
  - {name: touchdown, impulse: true, contacts: [left, right]}
  - {name: recovery, duration: 0.26, contacts: [left, right]}
baumgarte: {alpha: 0.0, beta: 100.0}   # thesis (grid search): position gain 0, velocity gain 100
restitution: 0.0
applied_limits: [torque]               # hard in both modes: box on u
stability: [cop, friction]             # penalised in mode `penalty`, hard in mode `constrained`
cop_fraction: 1.0                      # CoP rectangle = this fraction of the sole
min_normal_force: 0.0                  # (N) unilaterality f_z >= this
weights:                               # choose (thesis: Crocoddyl jumping defaults, tuned)
  foot_tracking: 1.0e+4                # swing feet in flight, piecewise-linear reference
  posture: 1.0e+1                      # state regularisation towards the nominal posture
  torque: 1.0e-2                       # control regularisation
  terminal: 1.0e+3                     # terminal state cost towards the (shifted) nominal pose
  touchdown_posture: 1.0e+1            # state regularisation at the impulse knot
  friction_penalty: 1.0e+1             # quadratic penalty outside the friction pyramid (mode penalty)
  cop_penalty: 1.0e+2                  # quadratic penalty outside the CoP rectangle (mode penalty)
posture_weights:                       # per-component weights of the posture (state) residual
  base_position: 0.0
  base_orientation: 500.0
  joint_position: 0.01
  base_velocity: 10.0
  joint_velocity: 1.0
terminal_weights:
  base_position: 1.0
  base_orientation: 500.0
  joint_position: 1.0
  base_velocity: 10.0
  joint_velocity: 1.0
