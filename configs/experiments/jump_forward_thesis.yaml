# The thesis's formulation of jump_forward.yaml (its Crocoddyl scripts): Baumgarte gains (0, 100),
# every knot 10 ms, friction and CoP on the whole sole (no yaw moment), torques the only limit.
# Its plans are not executable by flat rigid soles (they sink about 1-2 mm into the ground:
# docs/jumps.md); kept to reproduce the thesis's figures. Everything else as jump_forward.yaml.
id: jump_forward_thesis
extends: jump_forward
formulation: thesis
baumgarte: {alpha: 0.0, beta: 100.0}
contact_refinement: null
applied_limits: [torque]
stability: [cop, friction]
cop_fraction: 1.0
weights:
  yaw_penalty: null
  joint_position_penalty: null
