"""Restarts, so that the caller runs one solve and writes its result: mode constrained's
stagewise solver repeats a failed solve with the augmented-Lagrangian phase (``globalisation:
auto``, :func:`solve_with_restart`); the solves of one problem from several starts are combined
into one result and one verdict (:func:`combine_starts`)."""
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


def verdict_of(result) -> str:
    """``feasible``, ``infeasible`` or ``undecided``: the verdict a solve states with its
    evidence (``diagnostics["verdict"]``), ``undecided`` when it states none."""
    return ((getattr(result, "diagnostics", None) or {}).get("verdict") or {}).get(
        "verdict", "undecided")


def combine_starts(solves: list):
    """One result of the same problem solved from several starts, ``solves`` = ``[(start name,
    result)]`` in the order they were solved: the first whose verdict is ``feasible`` (a plan
    within every row proves it, whatever the other starts found), else the first certified
    ``infeasible``, else the first. The certificate of an infeasible verdict is local (a
    stationary point of the violation from that start); a second start that ends infeasible too
    is the evidence that two starts agree. The chosen result gets ``starts`` (per start: name,
    status, verdict, iterations; no run time: the solution JSON holds none) and its evidence
    names them; its timings add up all solves."""
    if not solves:
        raise ValueError("combine_starts: no solve")
    verdicts = [verdict_of(r) for _, r in solves]
    index = next((i for i, v in enumerate(verdicts) if v == "feasible"),
                 next((i for i, v in enumerate(verdicts) if v == "infeasible"), 0))
    name, chosen = solves[index]
    chosen.starts = [{"start": n, "status": r.status, "verdict": v,
                      "iterations": int(r.iterations)}
                     for (n, r), v in zip(solves, verdicts)]
    if len(solves) > 1:
        total = {}
        for _, r in solves:
            for key, value in r.timings.items():
                total[key] = total.get(key, 0.0) + value
        chosen.timings = total
        agree = sum(v == verdicts[index] for v in verdicts)
        each = ", ".join(f"{n}: {v}" for (n, _), v in zip(solves, verdicts))
        note = (f"; from {len(solves)} starts ({each}), {agree} of {len(solves)} "
                f"{verdicts[index]}, this plan from {name}")
        verdict = dict(chosen.diagnostics.get("verdict") or {})
        verdict["evidence"] = (verdict.get("evidence") or "") + note
        chosen.diagnostics["verdict"] = verdict
        if getattr(chosen, "feasibility", None):
            chosen.feasibility = dict(chosen.feasibility, evidence=verdict["evidence"],
                                      starts_agree=agree == len(solves))
    return chosen
