# Box-FDDP (the thesis's formulation): torque box on u, CoP/friction/limits as penalties.
name: penalty
max_iterations: 300
stop_tolerance: 1.0e-9        # stop when the squared norm of the (free) control gradient < this
gap_tolerance: 1.0e-9         # and every dynamics gap is below this
regularization: {initial: 1.0e-9, min: 1.0e-9, max: 1.0e+9, increase: 10.0, decrease: 10.0}
line_search: {step_factor: 0.5, min_step: 1.0e-3, armijo: [0.01, 2.0]}
