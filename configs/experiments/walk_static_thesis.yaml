# walk_static.yaml without the changes that make its plans executable by flat rigid soles: the
# Baumgarte gains (0, 35), friction only (no CoP or yaw term: stability from the CoM reference
# over the stance sole), the touchdown translation only, the joint limits at 1e1. Its CoP leaves
# the sole (RH5: 8.8 cm outside, mode constrained) and its soles sink 1.0-1.4 mm (Talos,
# docs/walks.md). Everything else as walk_static.yaml.
id: walk_static_thesis
extends: walk_static
formulation: thesis
baumgarte: {alpha: 0.0, beta: 35.0}
touchdown_orientation: null
stability: [friction]
cop_fraction: null
weights:
  joint_position_penalty: null
  cop_penalty: null
  impulse_cop_penalty: null
  yaw_penalty: null
