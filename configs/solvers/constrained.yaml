# Constrained DDP (docs/solver.md): torque box, friction pyramid and CoP rectangle (and joint
# bounds where an experiment applies them) as hard constraints, stagewise QPs solved by ProxQP.
# Warm start: `penalty` = the solution of the penalty formulation (configs/solvers/penalty.yaml
# settings); `none` = cold start from the penalty config's `initial_guess`, globalised by the
# augmented-Lagrangian phase below (docs/solver.md, "Cold start"). Measured on the whole catalogue
# (both robots, 2026-12-18, docs/solver.md "The whole catalogue from the `ballistic` guess"):
# every cold start converges; alone, cold takes 552 s against 600 s warm (penalty + constrained),
# but the workflow solves mode penalty anyway and reuses its saved solution, so there the warm
# start costs 387 s against 552 s. The default stays `penalty`; `none` when only mode constrained
# is wanted.
name: constrained
# algorithm: `stagewise` (wbto.solvers.constrained, the default) or `sqp`: the whole-horizon SQP
# (wbto.solvers.sqp, issue 27, docs/solver.md "Mode `constrained`, rebuilt"): one QP over all
# knots per iteration, the KKT test of the whole problem, `infeasible` only with the certificate
# of its restoration; it owns its globalisation (the keys `qp`, `regularization`, `line_search`,
# `globalisation`, `infeasibility`, `screening` and `stop_tolerance` are the stagewise solver's;
# `sqp` holds its own). The default stays stagewise until the SQP is measured better: on the
# catalogue's Talos forward jump from the penalty plan it took 100 iterations / 165 s (not at
# its KKT tolerance) against 33 / 9 s, and it did not decide Talos h = 0.3 in 100 (docs/solver.md).
algorithm: stagewise          # stagewise | sqp
# sweep_algorithm: the limit study's points (grid and bisection, a description with a `sweep`
# block; wbto.pipeline.solve.for_description), where the verdict is the result: the SQP decides
# all 11 points measured from their penalty plans (the stagewise solver 5 of them), in 0.5-5.5
# min per point (docs/solver.md, benchmarks/sqp_sweep_*.csv); no screening budgets.
sweep_algorithm: sqp          # stagewise | sqp
# sweep_stop: on a sweep point the SQP stops at its first gap-free iterate within every row
# (`feasible`: the point's question is whether its rows, the apex task included, can be met; a
# plan in the rows proves it, optimal or not) or runs to its KKT test (`kkt`). Measured before
# (docs/sweeps.md): a feasible point near the boundary spent 500-1400 s after it first met
# every row (RH5 h = 0.05 m: at iteration 35 of 100).
sweep_stop: feasible          # feasible | kkt
# sweep_starts: 2 = a sweep point whose first start finds no plan within every row is solved
# again from a second start (after a continuation start: sweep_second_start, below; else the
# nearest smaller point's plan): `feasible` when either finds one, `infeasible` when one is
# certified and neither finds one, the evidence naming both (the l1 certificate is local: RH5
# h = 0.10 m was certified from the continuation start and feasible from another,
# docs/sweeps.md).
sweep_starts: 2               # 1 | 2
# sweep_second_start: the other start of a point whose continuation start finds no plan within
# every row: `cold` = a penalty solve from the initial guess with the sweep's limit rows
# penalised at sweep_cold_limit_weight (wbto.pipeline.solve.limits_penalised; no plan of another
# point: the issue's cold start), `penalty` = the point's penalty plan (its sweep limits
# unweighted). Measured (benchmarks/two_starts_*.csv, docs/sweeps.md "Two starts", Talos, run 6's
# data): from the cold start the vertical points 0.11-0.14 m were feasible as from the chain,
# 0.17 / 0.20 / 0.30 m certified infeasible as from the chain, and 0.15 m, certified from the
# chain, feasible; the penalty plans certified feasible points infeasible (0 of 8 agreed).
sweep_second_start: cold      # cold | penalty
sweep_cold_limit_weight: 1.0e+6
# sweep_first_iterations: the first of two starts stops after this many iterations; the other
# start follows, and when it does not decide either the first goes on from where it stopped
# with the rest of max_iterations. Measured (make chapter5, 2026-12-24 late, RH5): the starts
# that decided did so in 1-43 iterations; the others crept in restoration to the 100-iteration
# budget (350-400 s each, l1 violation -1 % per iteration) before the other start decided.
# After a first start certified infeasible, the second start (a check of the certificate) gets
# this budget too (RH5 forward 0.40 / 0.50 m, 2026-12-25: certified from the chain in 21-22
# iterations, then 100 undecided iterations from the penalty plan, 5-6 min).
sweep_first_iterations: 50
# sqp.qp: the interior point of its QP (wbto.solvers.ipqp.IPSettings). On RH5 its residual
# stops at 1e-8..1e-6 (rounding through 140 knots of unstable dynamics), not at the 1e-9
# tolerance: `stalled` after 3 iterations without halving (10 before) gave the same steps to
# 1e-13 in 19-26 iterations instead of 27-41; the feasibility QPs of the restoration at its
# smallest proximal weight never reach the dual tolerance (their residual swings 4e-3..3) and
# stop at 50 (100 before; steps 6e-3 apart, violation removed the same to 6 digits).
# second_order_correction: restoration corrects a rejected full step once from the rows' values
# at it (Fletcher's Sl1QP) before backtracking. Measured side by side (2026-12-24, docs/solver.md
# "Second-order correction"): RH5 h = 0.20 m from its penalty plan certified in 21 iterations
# (40 without), Talos h = 0.30 m from the chain certified in 53 (undecided after 100 without).
sqp: {dual_tolerance: 1.0e-6, complementarity_tolerance: 1.0e-6, nu_initial: 10.0,
      stationarity: 1.0e-6, active_tolerance: 1.0e-3, restoration: l1, restoration_prox: 1.0e-6,
      close_gaps_first: true, second_order_correction: true,
      qp: {tolerance: 1.0e-9, max_iterations: 50, stall_iterations: 3}}
backend: native               # of its penalty warm start (Box-FDDP): native | python (NumPy reference)
warm_start: penalty           # penalty | none
max_iterations: 100
stop_tolerance: 1.0e-9        # sum_k |Qu + C'z + z_box|^2 (dual infeasibility squared)
gap_tolerance: 1.0e-9         # every dynamics gap below this
violation_tolerance: 1.0e-6   # largest constraint violation (N, N m, rad, rad/s)
qp: {tolerance: 1.0e-10, max_iterations: 200, max_inner_iterations: 100, elastic_weight: 1.0e+4}
regularization: {initial: 1.0e-9, min: 1.0e-9, max: 1.0e+9, increase: 10.0, decrease: 10.0}
line_search: {step_factor: 0.5, min_step: 1.0e-4, armijo: [0.01, 2.0]}
# Cold-start globalisation (wbto.solvers.augmented): method auto = AL phase when the start has
# gaps or a violation above trigger_violation (a penalty warm start skips it), then this solver.
globalisation: {method: auto, trigger_violation: 1.0, penalty_initial: 10.0, penalty_factor: 100.0,
                penalty_max: 1.0e+8, decrease: 0.25, violation_tolerance: 1.0e-3,
                inner_tolerance_initial: 1.0e-2, inner_tolerance_factor: 0.1,
                inner_max_iterations: 500, max_outer_iterations: 20,
                stall_outer: 4,           # stop when the best violation has not halved for 4
                max_inner_total: 1500}    # inner Box-FDDP iterations of the whole phase
# Infeasibility (wbto.solvers.feasibility, docs/solver.md "Infeasibility"): a solve that ends
# without convergence and with a violation above violation_tolerance minimises the violation of
# all rows over the nonlinear dynamics; `infeasible` only at a stationary point of it that is
# still positive (after a whole window of iterations: |grad V|^2 <= stationarity * V and V fell
# by less than `stall` during it); a feasible point found there restarts the stagewise
# iterations (restoration).
infeasibility: {certify: true, max_iterations: 500, window: 100, stationarity: 1.0e-6,
                stall: 1.0e-2, reg_min: 1.0e-8}
# Screening (wbto.pipeline.solve.screened, docs/sweeps.md "Screening"): a sweep point above a
# smaller point of its sweep that is certified infeasible (no feasible point between them) is
# solved with these budgets instead (stagewise iterations, AL inner iterations, minimum-violation
# iterations); its verdict is decided as for any point (infeasible only with the certificate).
screening: {max_iterations: 20, max_inner_total: 400, infeasibility_max_iterations: 200}
