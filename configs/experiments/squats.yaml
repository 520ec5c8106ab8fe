# Squats (thesis hardware chapter, reproduced in simulation: chapter 6), with the thesis's
# published settings (../shared/docs/thesis-experiments.md, last section): fast squats of 0.15 m
# CoM descent as a sequence of three problems of 70 knots each, the CoM reference going down
# piecewise linearly by 0.15 m and back up, plus 20 knots holding the CoM reference; each problem
# starts from the final state of the previous one (wbto.pipeline.sequence). Builder:
# src/wbto/problems/squat.py. Phases per squat: squat{i} (70) | hold{i} (20).
# dt: the thesis gives knot counts and "0.15 m in 2 s"; 0.03 s as its walks (choose), so a squat
# takes 2.1 s and its hold 0.6 s. CoM tracking 1e6 in x, y and z (the squat is a CoM motion);
# CoP (the whole sole) and friction as penalties, joint position / velocity limits penalty 1e1
# and the torque box, as the walks; each problem ends at rest (terminal rest, as the walks).
# wbto, so that flat rigid soles can execute the plans (docs/walks.md "Can flat feet execute"):
# Baumgarte position gain 400 (with 0 the soles sink 8.1 mm (Talos) during the three squats) and
# the joint position range at 1e8 (RH5's penalty plan left it by 0.055 rad at 1e1). The
# formulation without them is the variant `squats_thesis`.
formulation: executable
id: squats
chapter: 6
motion: squat
reduction: fixed_arms
dt: 0.03
squat:
  depth: 0.15          # (m) CoM descent
  count: 3             # squats, each its own problem, solved in sequence
  timing:
    squat: 2.10        # 70 knots: down by `depth` (at half) and back up
    hold: 0.60         # 20 knots: the CoM reference held at the nominal CoM
baumgarte: {alpha: 400.0, beta: 35.0}  # wbto: position gain 400 (the walks' (0, 35): choose)
restitution: 0.0
applied_limits: [torque, joint_position, joint_velocity]
stability: [cop, friction]
cop_fraction: 1.0
min_normal_force: 0.0
weights:
  friction_penalty: 1.0e+2
  cop_penalty: 1.0e+2
  joint_limit_penalty: 1.0e+1
  joint_position_penalty: 1.0e+8       # wbto: the joint position range
  posture: 1.0e+1
  torque: 1.0e-1
  com: 1.0e+6                          # thesis: CoM tracking 1e6
  terminal: 1.0e+3
  terminal_velocity: 1.0e+4
posture_weights:
  base_position: 0.0
  base_orientation: 10.0
  joint_position: 0.01
  group_overrides: {torso: 10.0}
  base_velocity: 10.0
  joint_velocity: 10.0
terminal_weights:
  base_position: 1.0
  base_orientation: 10.0
  joint_position: 1.0
  base_velocity: 10.0
  joint_velocity: 10.0
