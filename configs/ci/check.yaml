# What `make check` (workflow/ci/check.py) accepts. Not a Snakemake config.
plans:                       # every data/solutions/{robot}/{experiment}/{solver}.json
  status: [converged]
  task_achieved_required: true      # `task_achieved: false` fails (absent: not checked)
  physics_check_passed: true        # solution JSON physics_check.passed
  max_violation:                    # per solver mode, per kind (SI units, see docs/data-format.md)
    penalty: {cop: 0.05, friction: 1.0e-3, torque: 1.0e-6, cop_distance: 1.0e-3}
    constrained: {cop: 1.0e-6, friction: 1.0e-6, torque: 1.0e-6, cop_distance: 1.0e-6}
  touchdown:
    max_height_m: 1.0e-3            # |sole height| at the touchdown impulse
    max_placement_error_m: 5.0e-3   # horizontal landing placement error
  final_state:
    max_abs_velocity: 0.05          # plans end at rest
  # contact admissibility of every plan (solution JSON `executability`, docs/validation.md):
  # `required`, the conditions a plan of the default formulation must meet (every one: the soles
  # sink, lift and slip at most 0.5 mm and turn at most 0.1 deg where they landed); the plans of
  # the thesis's formulation (`formulation: thesis`) must fail `thesis_fails` (measured
  # 2026-12-25: its jumps sink 1.1 mm (Talos) and 2.0 mm (RH5), the check sees it).
  executability:
    required: [normal_force, friction, cop, yaw_moment, sole_sink, sole_lift, sole_slip,
               sole_rotation, joint_range]
    thesis_fails: [sole_sink]
numbers:                     # sidecars (figures/**/*.json) and table cells (thesis/generated/**/*.csv)
  rtol: 1.0e-2               # |actual - expected| <= atol + rtol |expected|
  atol: 1.0e-6
  ignore_keys: []            # e.g. [touchdown_times_s]
  # Iteration counts are path-dependent: the Talos vertical jump (penalty, from the thesis's
  # nominal start) took 410 Box-FDDP iterations on one machine and 367 on another (AMD EPYC,
  # the same code, OpenBLAS kernels), to the same optimum (cost within 1e-5). Cells of these
  # table columns (numbers inside the text too, e.g. '6 (+410)') are compared with this rtol.
  column_rtol: {"iter.": 0.25}
  row_rtol: {iterations: 0.25}   # the same for key-value rows (chapter-5 macros)
  # Absolute tolerances (SI) below sidecar keys of these names: the tangential forces of a
  # symmetric jump are round-off-sized (|Fy| ~ 0.03 N against ~900 N normal force) and differ by
  # 2 % between those machines.
  key_atol: {Fx: 0.05, Fy: 0.05}
images:                      # PNG of each baseline figure, rendered with pdftoppm
  dpi: 40
  tol: 3.0                   # RMS (0-255 scale) of matplotlib.testing.compare.compare_images
  baselines:                 # figure PDFs below figures/ with a baseline in tests/baselines/
    - chapter3/talos/contact_stability/cop_region.pdf
    - chapter3/talos/jump_forward/cop_modes.pdf
    - chapter5/talos/jump_vertical/joint_torques.pdf
    - chapter5/talos/jump_vertical/contact_wrenches.pdf
    - chapter5/rh5/jump_forward/stability.pdf
    - chapter5/rh5/jump_vertical/joint_states_constrained.pdf
    - chapter6/talos/jump_vertical/base_motion.pdf
thesis:
  overfull_budget: 0         # "Overfull \hbox" warnings allowed in thesis/build/thesis.log (measured: 0)
  allowed_missing:           # figures/tables the thesis may skip ("wbto: ... was not built")
    - "chapter4/*"           # no walking experiment is configured
    - "*/walk_*/*"
    - "*/jump_obstacles/*"
    - "chapter5/jump_obstacles_table.tex"
    - "chapter5/limits_table.tex"        # the CI profile has no `sweeps`
    - "chapter5/limits_hard_table.tex"
    - "*/limit_sweep/*"
  allowed_missing_without_rh5:
    - "*/rh5/*"
