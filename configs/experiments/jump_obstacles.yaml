# Jumps over obstacles (thesis chapter 5): three forward jumps of 0.60 m with the feet 0.25 m
# high over a box of 0.20 x 1.0 x 0.10 m half-way in each jump, solved as a sequence of three
# problems, each starting from the previous final state (wbto.pipeline.sequence). The thesis's
# published settings as in jump_forward.yaml (../shared/docs/thesis-experiments.md, last
# section); per jump: 45 knots double support, round(2 sqrt(2 h / g) / dt) = 45 flight knots for
# h = 0.25 m, the touchdown impulse, 25 recovery knots.
# Deviations of wbto (deliberate), besides those of jump_forward.yaml:
# - the swing soles follow the `smooth` reference (the same height profile as the thesis's
#   piecewise-linear one, horizontal progress 3 s^2 - 2 s^3): with the thesis's linear path the
#   toe of a 0.20 m sole passes 1.1 cm into the box's near edge (the builder checks the
#   references against the boxes, `obstacles.clearance`, and rejects such a config);
# - the torque box of the other jumps stays applied (the thesis: no limits in this motion):
#   MuJoCo clips the torques at the limits, so a plan beyond them could not be tracked; the
#   limit study reads the torque reserve (time at the limit) instead of an excess;
# - each jump ends at rest (`standing`, terminal rest), so that the next one starts standing;
# - the joint position limits are applied too (the thesis: torques only): without them the plans
#   leave the joint range (Talos torso_2_joint 0.35 rad below its lower limit through each
#   take-off and flight, RH5 LLKnee 0.59 rad past straight in the third take-off), which MuJoCo
#   enforces, and both sequences fell with every controller (docs/validation.md).
id: jump_obstacles
chapter: 5
motion: jump
reduction: arms_free
dt: 0.01
jump:
  length: 0.60       # (m) forward displacement of the feet per jump
  height: 0.25       # (m) apex height of the feet above the ground
  count: 3           # jumps in sequence, each solved from the previous final state
  swing_profile: smooth
obstacles:
  size: [0.20, 1.00, 0.10]   # (m) x (along the jump), y, z: one box half-way in each jump
  clearance: 0.02            # (m) smallest distance of the swing-sole references to a box
phases:              # in order; `contacts`: feet in contact; `impulse`: touchdown impact
  - {name: ground, duration: 0.45, contacts: [left, right]}            # 45 knots
  - {name: flight, duration: ballistic, contacts: []}                  # 45 knots for h = 0.25 m
  - {name: touchdown, impulse: true, contacts: [left, right]}
  - {name: recovery, duration: 0.25, contacts: [left, right], tasks: [com, feet, joint_posture]}
  - {name: standing, duration: 0.30, contacts: [left, right], tasks: [com, feet, joint_posture, rest]}
baumgarte: {alpha: 0.0, beta: 100.0}   # thesis (grid search): position gain 0, velocity gain 100
restitution: 0.0
applied_limits: [torque, joint_position]   # thesis: torques only; wbto adds the joint range (above)
stability: [cop, friction]             # penalised in mode `penalty`, hard in mode `constrained`
terminal_leg_speed: 0.025                # wbto: (rad/s) support legs' joint speeds at the last knot
                                       # (band row; the task check's final rest: 0.05)
cop_fraction: 0.9                      # wbto: CoP rectangle = 90 % of the sole (thesis 1.0), the wbc cop_margin
min_normal_force: 0.0                  # (N) unilaterality f_z >= this
weights:                               # Crocoddyl weights: w * 0.5 |W r|^2 (thesis values)
  friction_penalty: 1.0e+2             # friction pyramid, 4 facets (mu of the robot config)
  joint_limit_penalty: 1.0e+6          # wbto: quadratic barrier on the joint position range
  cop_penalty: 1.0e+3                  # CoP rectangle
  posture: 1.0e+1                      # state regularisation towards the nominal state
  torque: 1.0e-1                       # control regularisation
  foot_tracking: 1.0e+6                # swing feet in flight, piecewise-linear reference
  touchdown_placement: 1.0e+8          # impulse knot: sole translation to the landing point
  touchdown_posture: 1.0e+1            # impulse knot: state regularisation
  com: 1.0e+6                          # recovery: CoM to the nominal CoM moved by `length`
  feet_placement: 1.0e+6               # recovery: soles at the landing placement
  joint_posture: 1.0e+5                # recovery: joint angles to the nominal ones
  rest_velocity: 1.0e+2                # wbto, standing: all velocities to zero
  rest_wrench: 1.0e-1                  # wbto, standing: tangential forces and moments to zero
  terminal: 1.0e+3                     # wbto: terminal state cost towards the shifted nominal
  terminal_velocity: 1.0e+4            # wbto: terminal rest (penalty; equality when constrained)
posture_weights:                       # activation weights of the posture residual (thesis)
  base_position: 0.0
  base_orientation: 10.0
  joint_position: 0.01
  group_overrides: {torso: 50.0}   # the robot config's joint_groups.torso
  base_velocity: 10.0
  joint_velocity: 10.0
touchdown_weights:                     # activation weights at the impulse knot (thesis)
  base_position: 1.0
  base_orientation: 1.0
  joint_position: 0.1
  base_velocity: 10.0
  joint_velocity: 10.0
terminal_weights:                      # wbto
  base_position: 1.0
  base_orientation: 10.0
  joint_position: 1.0
  base_velocity: 10.0
  joint_velocity: 10.0
