"""One Crocoddyl Box-FDDP solve of a wbto problem's penalty build, with sweep timings (peer venv).

Usage::

    benchmarks/peers/.venv/bin/python benchmarks/peers/solve_boxfddp.py \
        --description D.json --init-npz GUESS.npz [--sweeps 5]

The problem is croc_problem's ``penalty`` build (the same costs, penalties and torque box as
wbto's mode penalty; checked by check_same_problem.py), solved by ``crocoddyl.SolverBoxFDDP``
with wbto's ``configs/solvers/penalty.yaml`` settings: stop threshold 1e-7, initial
regularisation 0.1, at most 500 iterations, from the xs, us of ``--init-npz`` (wbto's guess).
Then, at the solution, the median over ``--sweeps`` repetitions of one sweep of each part of an
iteration: ``problem.calc`` (all knots), ``problem.calcDiff``, ``backwardPass``,
``forwardPass(1)``. Prints one JSON line.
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
sys.path.insert(1, str(HERE.parent))  # benchmarks/timing.py

import croc_problem  # noqa: E402  (imports pinocchio before crocoddyl)
import crocoddyl  # noqa: E402
from timing import median_ms  # noqa: E402

STOP, REG_INITIAL, MAX_ITERATIONS = 1e-7, 0.1, 500  # configs/solvers/penalty.yaml


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--description", required=True)
    ap.add_argument("--init-npz", required=True, help="xs, us of the start (wbto's guess)")
    ap.add_argument("--sweeps", type=int, default=5)
    ap.add_argument("--save-iterates", help="npz of every iterate (xs, us flattened, times)")
    ap.add_argument("--same-test", action="store_true",
                    help="evaluate wbto's stopping test on every iterate (callback, timed)")
    a = ap.parse_args(argv)
    desc = croc_problem.load_description(a.description)
    problem, robot, _ = croc_problem.build(desc, "penalty")
    init = np.load(a.init_npz)
    xs0 = [np.array(x, float) for x in init["xs"]]
    us0 = [np.array(u, float) if m.nu else np.zeros(0)
           for u, m in zip(init["us"], problem.runningModels)]
    solver = crocoddyl.SolverBoxFDDP(problem)
    solver.th_stop = STOP
    # wbto's stopping test evaluated on Crocoddyl's iterates (issue 26: compare at the same
    # test): Qu of iteration k is computed at the iterate that iteration k-1 accepted
    lower = [np.asarray(m.u_lb) for m in problem.runningModels]
    upper = [np.asarray(m.u_ub) for m in problem.runningModels]
    trace = {"t0": None, "prev": None, "met": None, "costs": [], "times": []}

    def wbto_stop(qus, us):
        total = 0.0
        for qu, u, lo, hi in zip(qus, us, lower, upper):
            qu, u = np.asarray(qu), np.asarray(u)
            if not qu.size:
                continue
            at_lo, at_hi = u <= lo + 1e-10, u >= hi - 1e-10
            g = np.where((at_lo & (qu > 0)) | (at_hi & (qu < 0)), 0.0, qu)
            total += float(g @ g)
        return total

    class SameTest(crocoddyl.CallbackAbstract):
        def __init__(self):
            crocoddyl.CallbackAbstract.__init__(self)  # the binding needs its base constructed

        def __call__(self, s):
            now = time.perf_counter() - trace["t0"]
            prev = trace["prev"]
            if prev is not None and trace["met"] is None and prev["feasible"]:
                value = wbto_stop(s.Qu, prev["us"])
                if value < STOP:
                    trace["met"] = {"iterations": prev["iter"], "time_s": prev["time"],
                                    "stop": value}
            trace["prev"] = {"iter": int(s.iter) + 1, "time": now, "feasible": bool(s.isFeasible),
                             "us": [np.array(u) for u in s.us]}
            trace["costs"].append(float(s.cost))
            trace["times"].append(now)
            trace.setdefault("feasible", []).append(bool(s.isFeasible))
            if a.save_iterates:  # every accepted iterate, for wbto's test in wbto's process
                trace.setdefault("xs", []).append(np.array([np.array(x) for x in s.xs]))
                trace.setdefault("us", []).append(np.concatenate([np.array(u) for u in s.us]))

    if a.same_test:
        solver.setCallbacks([SameTest()])
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    start = time.perf_counter()
    trace["t0"] = start
    error = ""
    try:
        done = solver.solve(xs0, us0, MAX_ITERATIONS, False, REG_INITIAL)
    except Exception as err:  # a numerical failure inside Crocoddyl
        done, error = False, f"{type(err).__name__}: {err}"
    elapsed = time.perf_counter() - start
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    iters = int(solver.iter)
    status = ("numerical_failure" if error else "converged" if done else
              "max_iterations" if iters >= MAX_ITERATIONS else "stopped")
    xs, us = list(solver.xs), list(solver.us)
    sweeps = {}
    if not error:
        n = a.sweeps
        sweeps["calc"] = median_ms(lambda: problem.calc(xs, us), n)
        sweeps["calc_diff"] = median_ms(lambda: problem.calcDiff(xs, us), n)
        solver.setCandidate(xs, us, True)
        solver.calcDiff()
        try:  # at a point where Box-FDDP stopped early the full step may fail to roll out
            sweeps["backward"] = median_ms(solver.backwardPass, n)
            sweeps["forward"] = median_ms(lambda: solver.forwardPass(1.0), n)
        except Exception as err:
            error = f"sweep timing: {type(err).__name__}: {str(err).splitlines()[-1]}"
    if a.save_iterates and trace.get("xs"):
        np.savez(a.save_iterates, xs=np.array(trace["xs"]), us=np.array(trace["us"]),
                 times=np.array(trace["times"]))
    row = {"status": status, "iterations": iters, "solve_time_s": elapsed,
           "cpu_time_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
           "cost": float(solver.cost), "stop": float(solver.stop), "knots": int(problem.T),
           "feasible": bool(solver.isFeasible), "message": error,
           "sweep_ms": sweeps,
           "wbto_test": trace["met"], "cost_history": trace["costs"],
           "time_history": trace["times"], "feasible_history": trace.get("feasible", []),
           "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
