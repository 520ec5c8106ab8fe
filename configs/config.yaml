# What the pipeline builds: every robot x experiment x solver, and for the MuJoCo validation
# (chapter 6) every controller on the solutions of `validation_solver`. Targets of a robot whose
# description is not on this machine (RH5 without WBTO_RH5_DIR or ../shared/robots/rh5) are skipped.
# Override on the command line, e.g. `snakemake --config robots='[talos]'`.
robots: [talos, rh5]
experiments: [walk_static, walk_dynamic, walk_dynamic_cop50, jump_vertical, jump_forward]
solvers: [penalty, constrained]
controllers: [pd, feedback]
validation_solver: penalty       # the solution that chapter 6 tracks in MuJoCo
figures:
  tracking_joints: 4             # number of key joints in mujoco_tracking.pdf
  dpi: 150
paths:                           # relative to the project root
  configs: configs               # robots/, experiments/, solvers/, controllers/, simulation.yaml
