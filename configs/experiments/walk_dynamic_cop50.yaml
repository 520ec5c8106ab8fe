# Dynamic walk with the CoP region shrunk to 50 % of the sole (thesis chapter 4, "CoP50"; its
# scripts: a 0.10 x 0.04 m region on RH5). Everything else as in walk_dynamic.yaml (footsteps,
# timings, weights, thesis settings and wbto's deviations: see there).
# wbto, so that flat rigid soles can execute the plans (docs/walks.md "Can flat feet execute"):
# Baumgarte position gain 100, the 2 knots around each touchdown and take-off as 6 knots of 5 ms
# (the stance sole sank 0.5 mm in the last 30 ms knot before a touchdown), the yaw-moment bounds,
# the touchdown orientation weighed in mode penalty, the CoP penalty 1e4 (the touchdown
# impulses' 1e8), the joint position range at 1e8. The formulation without them is the variant
# `walk_dynamic_cop50_thesis`.
formulation: executable
id: walk_dynamic_cop50
chapter: 4
motion: walk
reduction: arms_free
dt: 0.03
walk:
  step_height: 0.05            # (m) apex of the swing sole above the ground
  com_reference: none          # none | stance (CoM (x, y) over the stance sole: static walk)
  swing_profile: smooth        # smooth (wbto: the sole lands vertically) | linear (thesis)
  footsteps:                   # displacement of a foot from its previous placement (its frame)
    - {foot: right, forward: 0.40}     # half stride
    - {foot: left, forward: 0.40}      # half stride: the feet end side by side, 0.40 m ahead
  timing:                      # (s), multiples of dt
    initial: 0.45              # double support before the first step (15 knots)
    single_support: 1.35       # per step (45 knots; stance:swing 1:3 with double_support)
    double_support: 0.45       # between steps (15 knots)
    final: 0.45                # double support after the last step (15 knots)
    standing: 0.30             # wbto: rest phase (10 knots)
baumgarte: {alpha: 100.0, beta: 35.0}  # wbto: position gain 100 (thesis, walks: 0, 35)
contact_refinement: {knots: 2, split: 6}  # wbto: 5 ms knots around touchdowns and take-offs
touchdown_orientation: true           # wbto: the landing sole's orientation in mode penalty too
restitution: 0.0
applied_limits: [torque, joint_position, joint_velocity]
stability: [cop, friction, yaw]        # wbto: the yaw moment too (thesis: cop, friction)
cop_fraction: 0.5                      # CoP rectangle shrunk to 50 % of the sole (RH5: 0.10 x 0.04 m)
impulse_cop_fraction: 1.0              # wbto: the touchdown impulses' CoP anywhere on the sole
                                       # (docs/walks.md: with 50 % there too, mode constrained
                                       # on RH5 stalls at a violation of 1e-5 N m s at the second
                                       # touchdown, a stationary point of the minimum-violation
                                       # solve)
min_normal_force: 0.0
weights:                               # Crocoddyl weights: w * 0.5 |W r|^2 (thesis values)
  friction_penalty: 1.0e+2
  cop_penalty: 1.0e+4                  # wbto (thesis: 1e2 in the dynamic walks, 1e3 in the jumps)
  impulse_cop_penalty: 1.0e+8          # wbto: the touchdown impulses' CoP (N s m)
  yaw_penalty: 1.0e+3                  # wbto
  joint_position_penalty: 1.0e+8       # wbto: the joint position range
  joint_limit_penalty: 1.0e+1          # thesis: quadratic barrier on the state bounds, walks
  posture: 1.0e+1
  torque: 1.0e-1
  foot_tracking: 1.0e+6
  touchdown_placement: 1.0e+8
  touchdown_posture: 1.0e+1
  rest_velocity: 1.0e+2                # wbto, standing
  rest_wrench: 1.0e-1                  # wbto, standing
  terminal: 1.0e+3                     # wbto
  terminal_velocity: 1.0e+4            # wbto
posture_weights:                       # thesis (walks: torso 10)
  base_position: 0.0
  base_orientation: 10.0
  joint_position: 0.01
  group_overrides: {torso: 10.0}
  base_velocity: 10.0
  joint_velocity: 10.0
touchdown_weights:                     # thesis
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
