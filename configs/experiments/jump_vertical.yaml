# Vertical jump (thesis chapter 5), with the thesis's published settings (its Crocoddyl scripts,
# ../shared/docs/thesis-experiments.md, last section): arms free (shoulders free; elbows, wrists
# and head locked), dt 0.01 s, no forward displacement, apex height of the feet 0.10 m.
# Knots: 45 double support (descent and take-off in one phase: the solver shapes them), flight
# round(2 sqrt(2 h / g) / dt) = 29, the touchdown impulse, 25 recovery knots.
# Deviations of wbto (deliberate):
# - a final standing phase (`standing`, 30 knots) and terminal rest terms, so that the plan ends
#   at rest (the thesis's plans end 0.25 s after touchdown, still moving);
# - the torque limits are a hard box on u in both modes (the thesis: Box-FDDP's box as well);
# - mode constrained makes the friction, CoP, touchdown placement and terminal rest terms hard
#   constraints (the thesis: penalties);
# - torque regularisation towards the quasi-static standing torques (not zero), so that a plan at
#   rest carries no internal squeeze between the feet;
# - plans a flat rigid sole can execute (docs/jumps.md "Can flat feet execute the jumps?"): the
#   Baumgarte position gain 200, the 3 knots after the touchdown and before the take-off split
#   into 1 ms knots, the sole's yaw-moment bounds and the joint position range. The thesis's
#   formulation is the variant `jump_vertical_thesis` (configs/experiments/jump_vertical_thesis.yaml).
formulation: executable
id: jump_vertical
chapter: 5
motion: jump
reduction: arms_free
dt: 0.01
jump:
  length: 0.0        # (m) forward displacement of the feet
  height: 0.10       # (m) apex height of the feet above the ground
phases:              # in order; `contacts`: feet in contact; `impulse`: touchdown impact
  - {name: ground, duration: 0.45, contacts: [left, right]}            # 45 knots
  - {name: flight, duration: ballistic, contacts: []}                  # 29 knots for h = 0.10 m
  - {name: touchdown, impulse: true, contacts: [left, right]}
  - {name: recovery, duration: 0.25, contacts: [left, right], tasks: [com, feet, joint_posture]}
  - {name: standing, duration: 0.30, contacts: [left, right], tasks: [com, feet, joint_posture, rest]}
baumgarte: {alpha: 200.0, beta: 100.0}  # wbto: position gain 200 (thesis, grid search: 0, 100)
contact_refinement: {knots: 3, split: 10}  # wbto: the 3 knots after the touchdown and before the
                                       # take-off as 10 knots of 1 ms each (docs/jumps.md)
restitution: 0.0
applied_limits: [torque, joint_position]  # thesis: torques only (hard box on u); wbto: the range
stability: [cop, friction, yaw]        # penalised in mode `penalty`, hard in mode `constrained`;
                                       # wbto: the yaw moment of the sole (thesis: cop, friction)
terminal_leg_speed: 0.025                # wbto: (rad/s) support legs' joint speeds at the last knot
                                       # (band row; the task check's final rest: 0.05)
cop_fraction: 0.95                     # wbto: CoP rectangle = 95 % of the sole (thesis: the whole
                                       # 0.20 x 0.08 m of RH5): mode penalty's residual stays inside
min_normal_force: 0.0                  # (N) unilaterality f_z >= this
weights:                               # Crocoddyl weights: w * 0.5 |W r|^2 (thesis values)
  friction_penalty: 1.0e+2             # friction pyramid, 4 facets (mu of the robot config)
  cop_penalty: 1.0e+3                  # CoP rectangle
  yaw_penalty: 1.0e+3                  # wbto: yaw-moment bounds of the sole
  joint_position_penalty: 1.0e+6       # wbto: quadratic barrier on the joint position range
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
