"""One CSQP solve (mim-solvers) of a wbto problem rebuilt in Crocoddyl (peer venv only).

Usage::

    benchmarks/peers/.venv/bin/python benchmarks/peers/solve_csqp.py \
        --description data/problems/talos/jump_forward.json --out /tmp/csqp.npz

The problem is croc_problem's ``constrained`` build (costs of role ``cost``; friction, CoP,
touchdown placement, terminal rest and the torque box as constraint rows), started from wbto's
initial guess of the penalty config (``--start nominal``: ``x0`` at every knot with the
quasi-static torques, zero in flight and at the impact). Writes ``xs`` (N+1, nx) and ``us``
(N, nu; zeros at the impact knot) to ``--out`` and prints one JSON line: status, iterations,
solve time, cost, CSQP's own KKT, gap and constraint norms, QP iterations, peak RSS, settings.

Settings (``SETTINGS``, all other CSQP parameters at mim-solvers' defaults): see
benchmarks/peers/README.md.
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import croc_problem  # noqa: E402  (imports pinocchio before crocoddyl)
import mim_solvers  # noqa: E402

SETTINGS = {
    "termination_tolerance": 1e-3,  # CSQP stops when its KKT residual < this (mim-solvers'
                                    # examples use 1e-3; default 1e-6)
    "max_iterations": 100,
    "eps_abs": 1e-6,  # ADMM QP absolute tolerance (default 1e-4)
    "eps_rel": 0.0,  # ADMM QP relative tolerance (default 1e-4)
    "max_qp_iters": 1000,  # mim-solvers' default
    "use_filter_line_search": True,  # mim-solvers' default
    "max_solve_time": 280.0,  # (s) CSQP returns after this (below the benchmark's 300 s)
}
# the primal tolerances of wbto's mode constrained (configs/solvers/constrained.yaml): the
# first CSQP iteration with gaps and constraint violation below them is recorded
GAP_TOLERANCE, VIOLATION_TOLERANCE = 1e-9, 1e-6


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--description", required=True)
    ap.add_argument("--out", required=True, help="npz with xs, us")
    ap.add_argument("--start", default="nominal", choices=("nominal", "rollout"))
    ap.add_argument("--init-npz", help="start from the xs, us of this npz instead (e.g. a wbto "
                    "solution written by bench_csqp.py)")
    ap.add_argument("--max-iterations", type=int, default=SETTINGS["max_iterations"])
    ap.add_argument("--termination-tolerance", type=float,
                    default=SETTINGS["termination_tolerance"])
    ap.add_argument("--eps-abs", type=float, default=SETTINGS["eps_abs"])
    ap.add_argument("--eps-rel", type=float, default=SETTINGS["eps_rel"])
    ap.add_argument("--max-qp-iters", type=int, default=SETTINGS["max_qp_iters"])
    ap.add_argument("--max-solve-time", type=float, default=SETTINGS["max_solve_time"])
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args(argv)
    desc = croc_problem.load_description(a.description)
    problem, robot, _ = croc_problem.build(desc, "constrained")
    xs0, us0 = croc_problem.initial_guess(desc, problem, a.start)
    if a.init_npz:
        init = np.load(a.init_npz)
        xs0 = [np.array(x, float) for x in init["xs"]]
        us0 = [np.array(u, float) if m.nu else np.zeros(0)
               for u, m in zip(init["us"], problem.runningModels)]
    solver = mim_solvers.SolverCSQP(problem)
    solver.termination_tolerance = a.termination_tolerance
    solver.eps_abs, solver.eps_rel = a.eps_abs, a.eps_rel
    solver.max_qp_iters = a.max_qp_iters
    solver.use_filter_line_search = SETTINGS["use_filter_line_search"]
    solver.max_solve_time = a.max_solve_time
    history = []
    t_start = [0.0]

    class Count(mim_solvers.CallbackAbstract):
        """Per iteration: time since the start of solve, cost, CSQP's gap and constraint
        norms, KKT residual, step, QP iterations."""

        def __init__(self):
            mim_solvers.CallbackAbstract.__init__(self)

        def __call__(self, s, *args):
            history.append({"iter": int(s.iter), "time_s": time.perf_counter() - t_start[0],
                            "cost": float(s.cost), "gap_norm": float(s.gap_norm),
                            "constraint_norm": float(s.constraint_norm), "kkt": float(s.KKT),
                            "step": float(s.stepLength), "qp_iters": int(s.qp_iters)})

    callbacks = [Count()] + ([mim_solvers.CallbackVerbose()] if a.verbose else [])
    solver.setCallbacks(callbacks)
    rss_before = rss_mb()
    start = t_start[0] = time.perf_counter()
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    error = ""
    try:
        done = solver.solve(xs0, us0, a.max_iterations, False)
    except Exception as err:  # a numerical failure inside Crocoddyl
        done, error = False, f"{type(err).__name__}: {err}"
    elapsed = time.perf_counter() - start
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    xs = np.array([np.array(x, float) for x in solver.xs])
    us = np.array([np.array(u, float) if len(u) else np.zeros(robot.nu) for u in solver.us])
    np.savez(a.out, xs=xs, us=us)
    kkt = float(solver.KKT)
    if error:
        status = "numerical_failure"
    elif done and kkt <= a.termination_tolerance:
        status = "converged"
    elif solver.iter >= a.max_iterations:
        status = "max_iterations"
    elif elapsed >= a.max_solve_time:
        status = "max_solve_time"
    else:
        status = "stopped"  # CSQP returned False before its iteration budget (no step)
    row = {"status": status, "iterations": int(solver.iter), "solve_time_s": elapsed,
           "cpu_time_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
           "cost": float(solver.cost), "kkt": kkt, "gap_norm": float(solver.gap_norm),
           "constraint_norm": float(solver.constraint_norm),
           "qp_iterations": int(sum(h["qp_iters"] for h in history)),
           "peak_rss_mb": rss_mb(),
           "rss_before_solve_mb": rss_before, "message": error,
           "settings": {**SETTINGS, "termination_tolerance": a.termination_tolerance,
                        "max_iterations": a.max_iterations, "eps_abs": a.eps_abs,
                        "eps_rel": a.eps_rel, "max_qp_iters": a.max_qp_iters,
                        "max_solve_time": a.max_solve_time,
                        "start": a.init_npz or a.start}}
    feas = next((h for h in history if h["gap_norm"] < GAP_TOLERANCE
                 and h["constraint_norm"] < VIOLATION_TOLERANCE), None)
    row["primal_tolerance_iteration"] = feas["iter"] if feas else None
    row["primal_tolerance_time_s"] = feas["time_s"] if feas else None
    row["primal_tolerance_cost"] = feas["cost"] if feas else None
    row["history"] = history
    print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
