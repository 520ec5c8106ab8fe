# Workflow profile: the pipeline on a SLURM cluster through snakemake-executor-plugin-slurm
# (the `slurm` extra: `make install-slurm`). On the cluster's login node, in the project folder
# on the shared file system (README "On a cluster"):
#
#   .venv/bin/snakemake --workflow-profile workflow/profiles/slurm all
#
# Account and partition: add `slurm_account: ...` and `slurm_partition: ...` under
# default-resources below (or in a copy of this folder, passed to --workflow-profile); without
# them the plugin guesses the account from your last jobs and SLURM takes its default partition.
# A key given on the command line replaces the whole key here (--default-resources replaces all
# of default-resources). `make slurm-test` runs this profile (with the test cluster's account and
# partition added) on a one-node SLURM of this machine (workflow/slurm/slurm_test.sh).
executor: slurm
jobs: 100                     # SLURM jobs queued or running at a time (the sweep: about 50 solves)
latency-wait: 60              # s: outputs written on a compute node may show late on the login node
rerun-incomplete: true        # as `make`: rebuild what an interrupted run left half-written
printshellcmds: true
max-jobs-per-timespan: 10/1s  # sbatch calls
max-status-checks-per-second: 1
slurm-init-seconds-before-status-checks: 20  # first job-state query after a submission (plugin: 40)

# Resources. The rules that compute declare theirs in workflow/rules/*.smk (`resources:`
# runtime in minutes -> sbatch -t, mem_mb in MB -> --mem; threads: 1 -> --cpus-per-task);
# default-resources are for the others, the figures and tables (and cpus_per_task = the rule's
# threads for every rule: 1 everywhere, one BLAS thread per job, see Snakefile).
#
# Where the numbers come from: `.venv/bin/python workflow/tools/size_resources.py build/ci/work`
# after `make check` (2026-12-18: 98 benchmark files logs/benchmarks/**.tsv of the CI profile,
# Talos and RH5, both jumps, both modes, three controllers, the reduced push study), merged with
# the long runs it lists in DOCUMENTED (README.md and docs/, and the 970-knot balance_one_leg
# solved and simulated once in a copy of the project). Declared = 2 x the largest run time,
# rounded up to 5, 10, 15, 20, 30, 45, 60, 90, 120, 180, 240 min, ..., and 2 x the largest peak
# RSS, rounded up to 500 MB (some rules more, as noted):
#
#   rule            largest run                                         peak RSS   declared
#   figures/tables  22 s (joint_states, RH5 forward jump)               114 MB     default: 10, 1000
#   fig_snapshots   19 s (EGL rendering)                                663 MB     10 min, 1500 MB
#   generate        2 s                                                 157 MB     5 min, 1000 MB
#   solve           2284 s: constrained, the Talos obstacle sweep       4000 MB    90 min, 8000 MB
#                   point (docs/sweeps.md); jumps 4-12 s at 508 MB;     (Talos balance_one_leg
#                   balance_one_leg 337 s                               constrained; penalty 1447)
#   sweep_boundary  about 4 bisection solves x 25 min (docs/sweeps.md)  as jumps   240 min, 3000 MB
#   check_physics   4 s                                                 195 MB     10 min, 1000 MB
#   simulate        28 s (balance_one_leg, wbc)                         476 MB     10 min, 1500 MB
#   push_study      6 min: wbc on the balancing (docs/validation.md)    414 MB     15 min, 1500 MB
#   video           900 frames x up to 1.62 s (docs/validation.md)      (EGL)      60 min, 2000 MB
#   thesis          latexmk, under a minute                             59 MB      10 min, 1000 MB
default-resources:
  runtime: 10
  mem_mb: 1000
  cpus_per_task: threads
