# One-leg balancing (thesis hardware chapter, reproduced in simulation: chapter 6), with the
# thesis's published settings (../shared/docs/thesis-experiments.md, last section): 240 knots
# shifting the CoM (x, y) over the left foot, 480 knots in which the right foot rises by
# (0, -0.05, 0.05) m and comes back, the touchdown, 240 knots shifting the CoM back to the centre.
# Built by the gait builder (src/wbto/problems/walk.py) as a static walk with one footstep of zero
# length whose swing apex lies 0.05 m outwards and 0.05 m up (`apex_offset`, `step_height`):
#   initial: CoM over the left foot (240) | step1_right (480) | touchdown1_right |
#   final: CoM back to the middle (240) | standing (10)
# dt: the thesis gives knot counts only; 0.03 s as its static walk (choose), so the motion takes
# 28.8 s. Baumgarte gains (100, 35) (below). Weights, limits and the other settings as
# walk_static.yaml (the thesis: CoM tracking x, y only 1e6, friction 1e2, joint limit penalty
# 1e1); the same deviations of wbto (standing phase and terminal rest, torque box hard in both
# modes), and one more: torque regularisation 1e-3 instead of the thesis's 1e-1 (below).
# wbto, so that flat rigid soles can execute the plans (docs/walks.md "Can flat feet execute"):
# the CoP within the sole (penalty 1e2, as the dynamic walk; the thesis: no CoP term, Talos's
# CoP at knot 0 was 5.5 cm beyond the toe). The formulation without it is the variant
# `balance_one_leg_thesis`.
formulation: executable
id: balance_one_leg
chapter: 6
motion: walk
reduction: fixed_arms
dt: 0.03
walk:
  step_height: 0.05            # (m) the foot rises by 0.05 m
  com_reference: stance
  swing_profile: smooth
  footsteps:
    - {foot: right, forward: 0.0, apex_offset: [0.0, -0.05]}   # ... and 0.05 m outwards
  timing:
    initial: 7.20              # 240 knots: CoM over the left foot
    single_support: 14.40      # 480 knots: the right foot up and back
    final: 7.20                # 240 knots: CoM back to the middle
    standing: 0.30             # wbto: rest phase (10 knots)
baumgarte: {alpha: 100.0, beta: 35.0}  # choose: a position gain, unlike the walks' (0, 35):
                                       # with alpha 0 the stance sole drifts 1.4 mm (1 mm into
                                       # the floor) during the 14.4 s single support (Talos),
                                       # with 100: 0.05 mm
restitution: 0.0
applied_limits: [torque, joint_position, joint_velocity]
stability: [cop, friction]             # wbto: the CoP (thesis: friction only)
min_normal_force: 0.0
weights:
  friction_penalty: 1.0e+2
  cop_penalty: 1.0e+2                  # wbto
  joint_limit_penalty: 1.0e+1
  posture: 1.0e+1
  torque: 1.0e-3           # choose (thesis 1e-1). With 1e-1, over the 14.4 s of single support
                           # the torque term outweighs the posture term: measured (Talos, penalty)
                           # the base rises 6 cm, the pelvis rolls 0.4 rad, torso_2 goes to -0.86
                           # rad (limit -0.26) and the lifted knee to -0.18 rad (limit 0), and mode
                           # constrained, with that knee limit hard (a straight, singular leg),
                           # did not converge in 15 min. With 1e-3: no joint beyond its limits in
                           # mode penalty (both robots), the lifted knee stays bent (0.56 rad),
                           # the pelvis rolls 0.15 rad; constrained converges (Talos 71 it. /
                           # 179 s, RH5 9 it. / 9 s). Posture 1e3 instead (the other choice) also
                           # worked but tracks the CoM 4 mm worse (docs/validation.md)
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
