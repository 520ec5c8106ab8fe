# balance_one_leg.yaml without the CoP condition that makes its plans executable by flat rigid
# soles (the thesis: friction only; Talos's CoP at knot 0 lies 5.5 cm beyond the toe,
# docs/walks.md). Everything else as balance_one_leg.yaml.
id: balance_one_leg_thesis
extends: balance_one_leg
formulation: thesis
stability: [friction]
weights:
  cop_penalty: null
