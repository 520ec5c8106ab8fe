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
#   enforces, and both sequences fell with every controller (docs/validation.md);
# - plans a flat rigid sole can execute (docs/jumps.md "The obstacle sequence"): the changes of
#   jump_vertical.yaml (1 ms knots around each touchdown and take-off, the yaw-moment bounds),
#   the touchdown placement with the sole's orientation, and the Baumgarte position gain 5000,
#   reached by a continuation of the penalty solve (400, 1000, 2500: from the initial guess a
#   high gain diverges). The formulation of the thesis (with the wbto changes above it) is the
#   variant `jump_obstacles_thesis` (configs/experiments/jump_obstacles_thesis.yaml). Measured:
#   Talos's executable sequence falls with `wbc` (2.8 s) where the thesis's stays upright; the
#   1 ms knots before the take-offs are what the QP cannot follow (docs/jumps.md).
formulation: executable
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
baumgarte:                             # wbto: position gain 5000 (thesis, grid search: 0, 100)
  alpha: 5000.0
  beta: 100.0
  continuation: [400.0, 1000.0, 2500.0]  # wbto: the penalty solve's gains before alpha
contact_refinement: {knots: 3, split: 10}  # wbto: the 3 knots after each touchdown and before
                                       # each take-off as 10 knots of 1 ms each (docs/jumps.md)
touchdown_orientation: true            # wbto: the touchdown placement term weighs the sole's
                                       # orientation too (thesis: translation only)
restitution: 0.0
applied_limits: [torque, joint_position]   # thesis: torques only; wbto adds the joint range (above)
stability: [cop, friction, yaw]        # penalised in mode `penalty`, hard in mode `constrained`;
                                       # wbto: the yaw moment of the sole (thesis: cop, friction)
terminal_leg_speed: 0.025                # wbto: (rad/s) support legs' joint speeds at the last knot
                                       # (band row; the task check's final rest: 0.05)
cop_fraction: 0.9                      # wbto: CoP rectangle = 90 % of the sole (thesis 1.0), the wbc cop_margin
min_normal_force: 0.0                  # (N) unilaterality f_z >= this
weights:                               # Crocoddyl weights: w * 0.5 |W r|^2 (thesis values)
  friction_penalty: 1.0e+2             # friction pyramid, 4 facets (mu of the robot config)
  joint_limit_penalty: 1.0e+6          # wbto: quadratic barrier on the joint velocity range
                                       # that the sweep adds (and the position range of
                                       # jump_obstacles_thesis)
  joint_position_penalty: 1.0e+9       # wbto: quadratic barrier on the joint position range
                                       # (1e6: Talos's torso 13 mrad beyond it in the flights)
  cop_penalty: 1.0e+3                  # CoP rectangle
  yaw_penalty: 1.0e+3                  # wbto: yaw-moment bounds of the sole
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
