# Constrained DDP (docs/solver.md): torque box, friction pyramid and CoP rectangle (and joint
# bounds where an experiment applies them) as hard constraints, stagewise QPs solved by ProxQP.
# Warm start: the solution of the penalty formulation (configs/solvers/penalty.yaml settings).
name: constrained
warm_start: penalty
max_iterations: 100
stop_tolerance: 1.0e-9        # sum_k |Qu + C'z + z_box|^2 (dual infeasibility squared)
gap_tolerance: 1.0e-9         # every dynamics gap below this
violation_tolerance: 1.0e-6   # largest constraint violation (N, N m, rad, rad/s)
qp: {tolerance: 1.0e-10, max_iterations: 200, max_inner_iterations: 100, elastic_weight: 1.0e+4}
regularization: {initial: 1.0e-9, min: 1.0e-9, max: 1.0e+9, increase: 10.0, decrease: 10.0}
line_search: {step_factor: 0.5, min_step: 1.0e-4, armijo: [0.01, 2.0]}
