# squats.yaml without the changes that make its plans executable by flat rigid soles: the walks'
# Baumgarte gains (0, 35) and the joint limits at 1e1. Its soles sink 8.1 mm (Talos) into the
# ground over the three squats (docs/walks.md). Everything else as squats.yaml.
id: squats_thesis
extends: squats
formulation: thesis
baumgarte: {alpha: 0.0, beta: 35.0}
weights:
  joint_position_penalty: null
