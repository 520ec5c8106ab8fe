# The thesis's formulation of jump_vertical.yaml (its Crocoddyl scripts): Baumgarte gains (0, 100),
# every knot 10 ms, friction and CoP on the whole sole (no yaw moment), torques the only limit.
# Its plans are not executable by flat rigid soles (they sink about 1-2 mm into the ground:
# docs/jumps.md); kept to reproduce the thesis's figures. Everything else as jump_vertical.yaml.
id: jump_vertical_thesis
extends: jump_vertical
formulation: thesis
baumgarte: {alpha: 0.0, beta: 100.0}
contact_refinement: null
applied_limits: [torque]
stability: [cop, friction]
cop_fraction: 1.0
weights:
  yaw_penalty: null
  joint_position_penalty: null
