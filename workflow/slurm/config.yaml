# Config of `make slurm-test` (workflow/slurm/slurm_test.sh): passed to Snakemake with
# `--configfile workflow/slurm/config.yaml` (merged over configs/config.yaml, as the CI profile
# configs/ci/config.yaml) in the two copies of the project under build/slurm/ (cluster-run:
# through the SLURM executor; local-run: --cores 2). A small part of the pipeline: Talos (built
# in), the vertical jump, both solver modes, one controller; no sweep, no push study.
robots: [talos]
experiments: [jump_vertical]
solvers: [penalty, constrained]
controllers: [pd]
validation_solver: penalty
sweeps: null                 # null: a mapping here would be merged into config.yaml's
push_study: null             # no chapter-6 push study
figures:
  tracking_joints: 4
  dpi: 150
paths:
  configs: configs
