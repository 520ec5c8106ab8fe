# Box-FDDP (the thesis's formulation): torque box on u, CoP/friction/limits as penalties.
# Settings of the thesis's published scripts: stop threshold 1e-7, initial regularisation 0.1,
# at most 500 iterations for the jumps, initial guess = the nominal state at every knot with the
# quasi-static torques (zero in flight). wbto's default guess `ballistic` is the thesis's with the
# flight knots on the free-fall arc of the nominal posture (no gaps in flight): same optima,
# Talos vertical jump 38 instead of 369-449 iterations (docs/solver.md, "Initial guess").
name: penalty
backend: native               # native (compiled core, src/native/) | python (the NumPy reference)
initial_guess: ballistic      # ballistic | nominal (thesis) | rollout (of the torques)
max_iterations: 500
stop_tolerance: 1.0e-7        # stop when the squared norm of the (free) control gradient < this
gap_tolerance: 1.0e-9         # and every dynamics gap is below this
regularization: {initial: 1.0e-1, min: 1.0e-9, max: 1.0e+9, increase: 10.0, decrease: 10.0}
line_search: {step_factor: 0.5, min_step: 1.0e-3, armijo: [0.01, 2.0]}
