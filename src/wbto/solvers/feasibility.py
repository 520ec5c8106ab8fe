"""Minimum-violation solve: evidence about the feasibility of the whole problem (issue 8).

When the constrained solver cannot meet its constraint rows, a single linearised stage QP that
has no solution says nothing about the problem. This module asks the problem itself: it
minimises the constraint violation of all rows of all knots jointly, over the nonlinear
dynamics and the hard torque box, and ignores the cost:

    min_{x, u}  V(x, u) = sum_t sum_i 0.5 * dist(g_t,i(x_t, u_t), [g_lower, g_upper])^2
    s.t.        x_{t+1} = f_t(x_t, u_t),  u_lower <= u_t <= u_upper,  x_0 fixed

(rows in their own units: N, N m, rad, rad/s). It is solved by Box-FDDP
(:mod:`wbto.solvers.fddp`) with the Gauss-Newton Hessian ``G' D G`` of ``V`` (``D``: rows
outside their interval and every equality row, whose ``dist^2 = (g - c)^2`` is smooth and has
its curvature also where it is met exactly, as in the AL phase); the regularisation of the solver keeps the singular Hessian of ``V``
invertible without adding a cost term, so the stationary point is that of ``V`` itself.

Verdicts (:func:`minimum_violation`):

- ``feasible``: a dynamically feasible trajectory (gaps below ``gap_tolerance``) with every row
  within ``violation_tolerance``: a restoration point for the constrained solver;
- ``infeasible``: Box-FDDP converged (projected gradient of ``V`` below its tolerance, gaps
  closed) to a strictly positive violation: a stationary point of the violation of the whole
  problem. This is local evidence (a local minimiser of ``V``; with a convex ``V``, e.g. linear
  dynamics and rows, it is the global minimum), not a global proof for nonlinear dynamics;
- ``inconclusive``: neither (the solve ran out of iterations or failed).

Pure state rows of knot 0 depend on ``x_0`` only: they are not optimised, but a violation there
counts (and makes the problem infeasible by itself).
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .fddp import BoxFDDP
from .problem import (ShootingProblem, StageModel, TerminalModel, changeable_rows,
                      row_violation)

VERDICTS = ("feasible", "infeasible", "inconclusive")


def _excess(g, lo, hi) -> np.ndarray:
    """Signed distance outside the interval: ``g - clip(g, lo, hi)`` (nc,)."""
    return g - np.clip(g, lo, hi)


class ViolationStage(StageModel):
    """Running stage whose cost is ``0.5 |excess(g)|^2`` of its rows (masked by ``mask``);
    dynamics, derivatives and control box of ``stage``."""

    def __init__(self, stage, mask):
        self.inner, self.mask = stage, np.asarray(mask, bool)
        self.eq = self.mask & (np.asarray(stage.g_lower) == np.asarray(stage.g_upper)) \
            if stage.nc else np.zeros(0, bool)
        self.nx, self.ndx, self.nu = stage.nx, stage.ndx, stage.nu
        self.nc = 0
        self.set_control_bounds(stage.u_lower, stage.u_upper)

    def create_data(self):
        return self.inner.create_data()

    def _p(self, g):
        return np.where(self.mask, _excess(g, self.inner.g_lower, self.inner.g_upper), 0.0)

    def calc(self, data, x, u):
        self.inner.calc(data, x, u)
        p = self._p(data.g) if self.inner.nc else np.zeros(0)
        data.cost = 0.5 * float(p @ p)

    def calc_diff(self, data, x, u):
        self.inner.calc_diff(data, x, u)
        _gauss_newton(data, self._p(data.g) if self.inner.nc else np.zeros(0), self.nu,
                      self.eq)


class ViolationTerminal(TerminalModel):
    def __init__(self, terminal):
        self.inner = terminal
        self.nx, self.ndx = terminal.nx, terminal.ndx
        self.eq = (np.asarray(terminal.g_lower) == np.asarray(terminal.g_upper)) \
            if terminal.nc else np.zeros(0, bool)
        self.nc = 0

    def create_data(self):
        return self.inner.create_data()

    def _p(self, g):
        return _excess(g, self.inner.g_lower, self.inner.g_upper)

    def calc(self, data, x):
        self.inner.calc(data, x)
        p = self._p(data.g) if self.inner.nc else np.zeros(0)
        data.cost = 0.5 * float(p @ p)

    def calc_diff(self, data, x):
        self.inner.calc_diff(data, x)
        _gauss_newton(data, self._p(data.g) if self.inner.nc else np.zeros(0), 0, self.eq)


def _gauss_newton(data, p, nu, eq) -> None:
    """Replace the cost derivatives of ``data`` by those of ``0.5 |p|^2`` with ``p`` (nc,) the
    excess of the rows: gradient ``G' p``, Gauss-Newton Hessian ``G' D G`` (``D``: rows with
    ``p != 0`` and the equality rows ``eq`` (nc,), bool, also where they are met exactly)."""
    ndx = data.Lx.shape[0]
    data.Lx, data.Lxx = np.zeros(ndx), np.zeros((ndx, ndx))
    data.Lu, data.Luu, data.Lxu = np.zeros(nu), np.zeros((nu, nu)), np.zeros((ndx, nu))
    act = (p != 0.0) | eq
    if not act.any():
        return
    Gx = data.Gx[act]
    data.Lx = Gx.T @ p[act]
    data.Lxx = Gx.T @ Gx
    if nu:
        Gu = data.Gu[act]
        data.Lu = Gu.T @ p[act]
        data.Luu = Gu.T @ Gu
        data.Lxu = Gx.T @ Gu


def _report(models, gs, top: int = 10) -> dict:
    """{max_violation, sum_violation, per_kind, violated_knots (sorted), worst: [[knot, kind,
    value], ...] (the ``top`` largest)} of the rows ``gs`` (one array per model)."""
    per_kind, rows = {}, []
    for t, (model, g) in enumerate(zip(models, gs)):
        if not model.nc:
            continue
        for kind, value in zip(model.g_kinds, row_violation(g, model.g_lower, model.g_upper)):
            per_kind[kind] = max(per_kind.get(kind, 0.0), float(value))
            if value > 0.0:
                rows.append((float(value), t, kind))
    rows.sort(key=lambda r: (-r[0], r[1], r[2]))
    return {"max_violation": rows[0][0] if rows else 0.0,
            "sum_violation": float(sum(r[0] for r in rows)),
            "per_kind": dict(sorted(per_kind.items())),
            "violated_knots": sorted({r[1] for r in rows}),
            "worst": [[t, kind, value] for value, t, kind in rows[:top]]}


def _evaluate(wrapped, xs, us) -> dict:
    """One sweep over the violation problem ``wrapped`` at ``(xs, us)``: {objective (V),
    max_gap, report (:func:`_report` of every row), fixed (largest violation of the rows of knot
    0 that no control changes)}."""
    state = wrapped.state
    value, gap, gs = 0.0, float(np.max(np.abs(state.difference(xs[0], wrapped.x0)))), []
    for st, x, u, xn in zip(wrapped.stages, xs, us, xs[1:]):
        d = st.create_data()
        st.calc(d, x, u)
        value += d.cost
        gap = max(gap, float(np.max(np.abs(state.difference(xn, d.xnext)))))
        gs.append(np.asarray(d.g, float))
    d = wrapped.terminal.create_data()
    wrapped.terminal.calc(d, xs[-1])
    gs.append(np.asarray(d.g, float))
    models = [st.inner for st in wrapped.stages] + [wrapped.terminal.inner]
    st0 = wrapped.stages[0]
    fixed = row_violation(gs[0], st0.inner.g_lower, st0.inner.g_upper)[~st0.mask] \
        if st0.inner.nc else np.zeros(0)
    return {"objective": float(value + d.cost), "max_gap": gap, "report": _report(models, gs),
            "fixed": float(fixed.max()) if fixed.size else 0.0}


def violation_report(problem, xs, us, top: int = 10) -> dict:
    """Violation of every row of ``problem`` at ``(xs, us)`` (:func:`_report`)."""
    gs = []
    for st, x, u in zip(problem.stages, xs, us):
        d = st.create_data()
        st.calc(d, x, u)
        gs.append(np.asarray(d.g, float))
    d = problem.terminal.create_data()
    problem.terminal.calc(d, xs[-1])
    gs.append(np.asarray(d.g, float))
    return _report(list(problem.stages) + [problem.terminal], gs, top)


def minimum_violation(problem: ShootingProblem, settings, xs, us) -> dict:
    """Minimise the constraint violation of ``problem`` from ``(xs, us)`` (module docstring).

    ``settings``: a :class:`wbto.solvers.constrained.ConstrainedSettings`; uses
    ``violation_tolerance``, ``gap_tolerance``, the ``feasibility_*`` fields and the AL inner
    solver's regularisation and step settings. Box-FDDP runs in windows of
    ``feasibility_window`` iterations (at most ``feasibility_max_iterations`` in all) until
    ``V <= 0.5 violation_tolerance^2``. ``infeasible`` needs a whole window after which the
    point is relatively stationary (``|P(grad_u V)|^2 <= feasibility_stationarity * V``: at a
    positive minimum the gradient vanishes while ``V`` does not) and ``V`` fell by less than
    ``feasibility_stall`` (relative) during that window, gaps closed and a violation above
    ``violation_tolerance``. A slowly creeping solve towards a feasible point is thus not called
    infeasible after a few short steps. Returns {verdict, xs, us, iterations,
    rounds, status (of the last Box-FDDP round), stop, objective (V), max_gap, time_s, report
    (:func:`violation_report` of the end point), start (its report of the start)}.
    """
    s = settings
    t0 = time.perf_counter()
    xs = [np.asarray(x, float) for x in xs]
    us = [np.asarray(u, float) for u in us]
    masks = changeable_rows(problem, xs[0], us[0])
    wrapped = ShootingProblem(problem.x0,
                              tuple(ViolationStage(st, m) for st, m in zip(problem.stages, masks)),
                              ViolationTerminal(problem.terminal), problem.state)
    start = _evaluate(wrapped, xs, us)
    floor = 0.5 * s.violation_tolerance ** 2  # V below this: every row within the tolerance
    base = replace(s, verbose=False, stop_tolerance=1e-3 * floor,
                   reg_initial=max(s.al_inner_reg_initial, s.reg_min),
                   reg_min=max(s.reg_min, s.feasibility_reg_min), min_step=s.al_inner_min_step)
    iterations, rounds, stationary = 0, 0, False
    res = None
    value = start["objective"]
    start_closed = start["max_gap"] < s.gap_tolerance
    while iterations < s.feasibility_max_iterations:
        if value <= floor and (rounds or start_closed):
            break
        rounds += 1
        window = min(s.feasibility_window, s.feasibility_max_iterations - iterations)
        res = BoxFDDP(wrapped, replace(base, max_iterations=window)).solve(xs, us)
        iterations += max(res.iterations, 1)
        if not np.isfinite(res.cost) or res.status not in ("converged", "max_iterations"):
            break
        xs, us = res.xs, res.us
        before, value = value, float(res.cost)
        if res.status == "converged":  # |P(grad_u V)|^2 below 1e-3 * floor: a stationary point
            if value > floor and res.max_gap < s.gap_tolerance and \
                    res.stop <= s.feasibility_stationarity * value:
                stationary = True
                break
            continue  # V <= floor next
        # a whole window of iterations: relatively stationary and V no longer decreasing
        if res.max_gap < s.gap_tolerance and res.stop <= s.feasibility_stationarity * value \
                and before - value <= s.feasibility_stall * before:
            stationary = True
            break
    end = _evaluate(wrapped, xs, us)
    report, gaps = end["report"], end["max_gap"]
    closed = np.isfinite(gaps) and gaps < s.gap_tolerance
    report["fixed_rows_violation"] = end["fixed"]
    if end["fixed"] > s.violation_tolerance:
        verdict = "infeasible"  # rows of knot 0 that depend on the fixed x_0 only
    elif closed and report["max_violation"] <= s.violation_tolerance:
        verdict = "feasible"
    elif closed and stationary and report["max_violation"] > s.violation_tolerance:
        verdict = "infeasible"
    else:
        verdict = "inconclusive"
    return {"verdict": verdict, "xs": xs, "us": us, "iterations": iterations, "rounds": rounds,
            "status": res.status if res else "not_run",
            "stop": float(res.stop) if res else float("nan"), "objective": value,
            "max_gap": float(gaps), "time_s": time.perf_counter() - t0, "report": report,
            "start": start["report"]}
