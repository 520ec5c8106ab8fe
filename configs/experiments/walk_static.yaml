# Static walk (thesis chapter 4), with the thesis's published settings (its Crocoddyl scripts,
# ../shared/docs/thesis-experiments.md, last section): fixed arms, dt 0.03 s, 90 double-support
# and 90 single-support knots per step, step length 0.10 m, step height 0.05 m. The CoM (x, y)
# tracks a reference over the stance sole (com_reference: stance): it moves during each double
# support and is held during single support, so that the robot stays quasi-statically stable;
# friction, no CoP term (stability comes from the CoM reference), joint position / velocity
# limits (penalty 1e1) and torque limits. Phases (the gait builder, src/wbto/problems/walk.py):
#   initial: CoM over the left foot (90) | step1_right (90) | touchdown1_right |
#   double_support1: CoM over the right foot (90) | step2_left (90) | touchdown2_left |
#   final: CoM back to the middle (90) | standing (10)
# Deviations of wbto (as in walk_dynamic.yaml): the standing phase and terminal rest; the torque
# box hard in both modes; mode constrained makes friction, joint limits, touchdown placements and
# the terminal rest hard constraints. Baumgarte gains: the thesis gives them for the dynamic walk
# only; the same (0, 35) here (choose).
# wbto, so that flat rigid soles can execute the plans (docs/walks.md "Can flat feet execute"):
# Baumgarte position gain 100 (with 0 the soles sink 1.0-1.4 mm, Talos), the CoP within 95 % of
# the sole (penalty 1e4, the touchdown impulses' 1e8) and the yaw-moment bounds (the thesis: no
# CoP term, stability from the CoM reference: RH5's left CoP 8.8 cm outside its sole), the
# touchdown orientation weighed in mode penalty, the joint position range at 1e6. The
# formulation without them is the variant `walk_static_thesis`.
formulation: executable
id: walk_static
chapter: 4
motion: walk
reduction: fixed_arms
dt: 0.03
walk:
  step_height: 0.05
  com_reference: stance
  swing_profile: smooth        # smooth (wbto: the sole lands vertically) | linear (thesis)
  footsteps:
    - {foot: right, forward: 0.10}
    - {foot: left, forward: 0.10}
  timing:
    initial: 2.70              # 90 knots: CoM over the left foot
    single_support: 2.70       # 90 knots per step
    double_support: 2.70       # 90 knots: CoM over the next stance foot
    final: 2.70                # 90 knots: CoM back to the middle
    standing: 0.30             # wbto: rest phase (10 knots)
baumgarte: {alpha: 100.0, beta: 35.0}  # wbto (the dynamic walk's (0, 35) in the thesis)
touchdown_orientation: true           # wbto: the landing sole's orientation in mode penalty too
restitution: 0.0
applied_limits: [torque, joint_position, joint_velocity]
stability: [cop, friction, yaw]        # wbto (thesis: friction only)
cop_fraction: 0.95                     # wbto: CoP within 95 % of the sole
min_normal_force: 0.0
weights:
  friction_penalty: 1.0e+2
  joint_limit_penalty: 1.0e+1
  joint_position_penalty: 1.0e+6       # wbto: the joint position range
  cop_penalty: 1.0e+4                  # wbto
  impulse_cop_penalty: 1.0e+8          # wbto: the touchdown impulses' CoP (N s m)
  yaw_penalty: 1.0e+3                  # wbto
  posture: 1.0e+1
  torque: 1.0e-1
  foot_tracking: 1.0e+6
  com: 1.0e+6                          # thesis: CoM tracking (x, y) 1e6
  touchdown_placement: 1.0e+8
  touchdown_posture: 1.0e+1
  rest_velocity: 1.0e+2
  rest_wrench: 1.0e-1
  terminal: 1.0e+3
  terminal_velocity: 1.0e+4
posture_weights:
  base_position: 0.0
  base_orientation: 10.0
  joint_position: 0.01
  group_overrides: {torso: 10.0}
  base_velocity: 10.0
  joint_velocity: 10.0
touchdown_weights:
  base_position: 1.0
  base_orientation: 1.0
  joint_position: 0.1
  base_velocity: 10.0
  joint_velocity: 10.0
terminal_weights:
  base_position: 1.0
  base_orientation: 10.0
  joint_position: 1.0
  base_velocity: 10.0
  joint_velocity: 10.0
