# CI profile of `make check` (workflow/ci/check.sh): passed to Snakemake with
# `--configfile configs/ci/config.yaml` (merged over configs/config.yaml) and built in a copy of
# the project under build/ci/ (so it never touches data/, figures/ or thesis/build/ of the
# normal build). Pinned here so that a change of configs/config.yaml does not change what the
# committed expected values (tests/expected/) and baseline images (tests/baselines/) describe.
# Both robots (RH5 only if WBTO_RH5_DIR or ../shared/robots/rh5 exists), both jumps (the thesis
# text quotes tables of jump_vertical and figures of jump_forward, so a thesis without either
# has undefined references), both solver modes, the three controllers (pd, feedback, wbc).
# Measured on 2 cores: 2 min 22 s from scratch (`--fresh`, two controllers), about 30 s when
# only figure/table code changed.
robots: [talos, rh5]
# jump_vertical_thesis: the thesis's formulation, whose plans make check requires to fail the
# executability check (configs/ci/check.yaml `plans.executability.thesis_fails`)
experiments: [jump_vertical, jump_forward, jump_vertical_thesis]
solvers: [penalty, constrained]
controllers: [pd, feedback, wbc]
validation_solver: penalty
sweeps: null                 # no system-limit sweep (null: a mapping here would be merged into
                             # config.yaml's, not replace it)
figures:
  tracking_joints: 4
  dpi: 150
paths:
  configs: configs
# the chapter-6 push study, reduced: the QP stabilizer only, in the hold, to 0.25 x the weight
# (four simulations per plan instead of about eight per situation and controller)
push_study:
  push: {duration_s: 0.1, direction: [0, 1, 0], delay_s: 0.5}
  at: [hold]
  upper: 1.0
  tolerance: 0.25
  controllers: [wbc]
