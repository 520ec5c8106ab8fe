"""Mode constrained's stagewise solver with its own restart: from a start that skips the
augmented-Lagrangian phase, a failed solve is repeated with it (``globalisation: auto``), so that
the caller runs one solve and writes its result."""
from __future__ import annotations

import sys
import time
from dataclasses import replace

from .constrained import ConstrainedFDDP


def solve_with_restart(problem, settings, al_rows, xs0, us0):
    """:class:`ConstrainedFDDP` from (xs0, us0), with the retry of ``globalisation: auto``.

    ``auto`` skips the augmented-Lagrangian (AL) phase when the start is nearly feasible (a
    penalty warm start). When the stagewise iterations then fail (not converged), the solve is
    repeated from the same start with the AL phase (``augmented_lagrangian``): measured on the
    walks, where the touchdown rows of an impulse knot (its placement equality and the
    friction / CoP of its impulses: pure state rows, reachable only through the control of the
    knot before) make the stage QP there infeasible from the penalty solution, while the AL
    phase followed by the stagewise iterations converges (docs/solver.md, "Walks"). The first
    attempt skips the infeasibility certificate (the retry runs it when it fails too). The result
    reports both attempts (``result.attempts``): status, iterations, time; its
    ``timings``, ``iterations`` and ``history`` add up both."""
    if settings.globalisation != "auto":
        result = ConstrainedFDDP(problem, settings, al_rows).solve(xs0, us0)
        result.attempts = []
        return result
    solver = ConstrainedFDDP(problem, replace(settings, certify_infeasibility=False), al_rows)
    first = solver.solve(xs0, us0)
    first.attempts = []
    if first.status == "converged":
        return first
    if first.al_phase is not None:
        # the start ran the AL phase already (a resampled continuation start has gaps, a
        # penalty plan beyond the joint limits a violation above trigger_violation): no retry,
        # but the verdict of the minimum-violation solve from its end point, as a solve with
        # certify_infeasibility does (measured: without it such a point ended `diverged`
        # without evidence)
        if settings.certify_infeasibility:
            solver.settings = settings
            t0, before = time.perf_counter(), first.timings.get("total", 0.0)
            first = solver._certify(first, t0, None)
            first.timings = dict(solver.timings, total=before + time.perf_counter() - t0)
            if first.status == "stalled":
                first.status = "diverged"
            first.attempts = []
        return first
    print(f"[constrained] stagewise iterations from the start ended {first.status}: "
          "retrying with the augmented-Lagrangian phase", file=sys.stderr, flush=True)
    second = ConstrainedFDDP(problem, replace(settings, globalisation="augmented_lagrangian"),
                             al_rows).solve(xs0, us0)
    second.attempts = [
        {"globalisation": "auto (AL phase skipped)", "status": first.status,
         "iterations": first.iterations, "message": first.message,
         "time_s": first.timings.get("total", 0.0)},
        {"globalisation": "augmented_lagrangian", "status": second.status,
         "iterations": second.iterations, "message": second.message,
         "time_s": second.timings.get("total", 0.0)}]
    for key, value in first.timings.items():
        second.timings[key] = second.timings.get(key, 0.0) + value
    second.iterations += first.iterations
    second.history = list(first.history) + list(second.history)
    return second
