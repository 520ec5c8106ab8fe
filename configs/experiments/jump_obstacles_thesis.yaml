# The thesis's formulation of jump_obstacles.yaml (its Crocoddyl scripts): Baumgarte gains
# (0, 100), every knot 10 ms, friction and CoP (no yaw moment), the touchdown placement on the
# sole's translation only; with the other deviations of wbto listed in jump_obstacles.yaml (the
# smooth swing path, the torque box, the final rest, the joint position range with weight 1e6).
# Its plans are not executable by flat rigid soles (they sink about 6 mm into the ground:
# docs/jumps.md); kept to reproduce the thesis's figures. Everything else as jump_obstacles.yaml.
id: jump_obstacles_thesis
extends: jump_obstacles
formulation: thesis
baumgarte: {alpha: 0.0, beta: 100.0, continuation: null}
contact_refinement: null
touchdown_orientation: null
stability: [cop, friction]
weights:
  joint_position_penalty: null
  yaw_penalty: null
