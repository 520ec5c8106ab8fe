# walk_dynamic_cop50.yaml without the changes that make its plans executable by flat rigid soles: the
# thesis's Baumgarte gains (0, 35), every knot 30 ms, friction and CoP (no yaw moment, CoP
# penalty 1e2), the touchdown translation only, the joint limits at 1e1. Its stance soles sink
# up to 1.4 mm and turn at the touchdowns (docs/walks.md). Everything else as walk_dynamic_cop50.yaml.
id: walk_dynamic_cop50_thesis
extends: walk_dynamic_cop50
formulation: thesis
baumgarte: {alpha: 0.0, beta: 35.0}
contact_refinement: null
touchdown_orientation: null
stability: [cop, friction]
weights:
  cop_penalty: 1.0e+2
  impulse_cop_penalty: null
  yaw_penalty: null
  joint_position_penalty: null
