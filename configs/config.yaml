# What the pipeline builds: every robot x experiment x solver, and for the MuJoCo validation
# (chapter 6) every controller on the solutions of `validation_solver`. Targets of a robot whose
# description is not on this machine (RH5 without WBTO_RH5_DIR or ../shared/robots/rh5) are skipped.
# Override on the command line, e.g. `snakemake --config robots='[talos]'`.
robots: [talos, rh5]
# `{id}_thesis`: the thesis's formulation of an experiment whose default (wbto's) makes plans that
# flat rigid soles can execute (docs/validation.md "The executability table"), built beside it
experiments: [walk_static, walk_dynamic, walk_dynamic_cop50, balance_one_leg, squats, jump_vertical,
              jump_forward, jump_obstacles, walk_static_thesis, walk_dynamic_thesis,
              walk_dynamic_cop50_thesis, balance_one_leg_thesis, squats_thesis,
              jump_vertical_thesis, jump_forward_thesis, jump_obstacles_thesis]
solvers: [penalty, constrained]
controllers: [pd, feedback, wbc]
validation_solver: penalty       # the solution that chapter 6 tracks in MuJoCo
# Chapter 6: the largest push each controller survives (wbto.pipeline.push, docs/validation.md),
# by bisection of the push's weight fraction in [0, upper] to `tolerance`: a push along
# `direction` (world) on the base for `duration_s`, `delay_s` into the final hold (`hold`) and
# after the first touchdown that ends a step (`double_support`: the walks and the balancing).
# `controllers` (optional): the controllers studied (default: all). null: no push study.
push_study:
  push: {duration_s: 0.1, direction: [0, 1, 0], delay_s: 0.5}
  at: [hold, double_support]
  upper: 1.0
  tolerance: 0.02
# Chapter 5 system-limit study (wbto.pipeline.sweep, docs/sweeps.md): each value makes a sweep
# point, the experiment with `key` set to it, e.g. data/solutions/rh5/jump_vertical@height=0.2/
# {penalty,constrained}.json. `limits` are added with zero penalty weight: mode penalty solves
# the thesis's formulation (torque box only) and the table reads which limits its plan breaks;
# mode constrained makes them hard (is a jump possible within every limit?). `apex`: the jump's
# apex task check (soles' height within 20 % of jump.height, jump.apex_bounds) as rows too, so
# that a plan within the rows is a jump of that height. Add a value for a finer grid. `origin`:
# the point of another sweep that is this sweep's experiment with its key at 0 (continuation).
# Modes the sweep points are solved in. Mode constrained (every limit hard, continuation from the
# nearest smaller point within limits, screening above a certified infeasible point, the
# boundary bisection, the hard-limit table) is what `make chapter5` adds; not in `make`:
# measured 2026-12-25 (docs/sweeps.md), a feasible point takes 6-100 s, a point beyond the
# feasibility boundary 1.5-10 min (two starts), and `make chapter5` with both robots 47 min on
# 2 cores. Add `constrained` here to build it with everything.
sweep_solvers: [penalty]
# The feasibility boundary (mode constrained, workflow/rules/sweeps.smk, docs/sweeps.md), to
# `tolerance` (m; `tolerances`: per sweep). `method: march` (default): from the largest feasible
# grid value, step up a tolerance at a time, each value from the plan below it, until one is
# certified infeasible (from a plan a tolerance away), then probe two tolerances above it once
# (feasible: the march goes on). `bisect`: bisect between the largest feasible and the smallest
# infeasible grid value, confirm the upper end from the plan a tolerance below it and probe
# above it (measured 2026-12-25: certificates from farther than a tolerance were contradicted
# one after the other, so the bisection spent its solves on confirmations). Where no grid point
# is feasible, halve the smallest infeasible value towards 0 first (both methods). At most
# `max_solves` solves per robot and sweep (measured 2026-12-25: Talos forward took 17, from
# 0.40 m to [0.68, 0.70] m). `experiments` (optional): the sweeps to bound (default: every sweep
# with at least two values).
sweep_boundary: {tolerance: 0.01, tolerances: {jump_forward: 0.02}, max_solves: 36,
                 method: march}
sweeps:
  jump_vertical: {key: jump.height, values: [0.01, 0.05, 0.10, 0.20, 0.30],            # (m)
                  limits: [joint_position, joint_velocity, apex]}
  jump_forward: {key: jump.length, values: [0.10, 0.20, 0.30, 0.40, 0.50],             # (m)
                 limits: [joint_position, joint_velocity, apex],            # at h = 0.10 m
                 # length 0 is the vertical jump of the same height (checked): its plan starts
                 # the forward points below which no forward point is within limits
                 origin: {sweep: jump_vertical, value: 0.10}}
  jump_obstacles: {key: jump.length, values: [0.60],                 # 3 jumps, h = 0.25 m
                   limits: [joint_position, joint_velocity],
                   # each jump first starts from the experiment's own constrained plan (the same
                   # knots without the velocity rows), then from the point's penalty plan
                   experiment_start: true}
figures:
  tracking_joints: 4             # number of key joints in mujoco_tracking.pdf
  dpi: 150
paths:                           # relative to the project root
  configs: configs               # robots/, experiments/, solvers/, controllers/, simulation.yaml
# `wbto robot check CONFIG` (wbto.robots.check): a robot config is refused when a sole of its
# nominal posture is not flat on the ground (height above sole_height m, or its z axis more than
# sole_tilt rad from the vertical) or when the nominal CoM lies less than com_margin m inside
# the support polygon (the convex hull of both sole rectangles). Measured tilts: Talos's SRDF
# half_sitting 1.7e-3 rad, RH5's thesis posture 1.0e-5 rad, G1's solved posture < 1e-15 rad.
robot_check: {sole_height: 1.0e-6, sole_tilt: 5.0e-3, com_margin: 0.0}
