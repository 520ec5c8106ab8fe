"""Minimum-violation solve: evidence about the feasibility of the whole problem (issue 8).

When the constrained solver cannot meet its constraint rows, a single linearised stage QP that
has no solution says nothing about the problem. This module asks the problem itself: it
minimises the constraint violation of all rows of all knots jointly, over the nonlinear
dynamics and the hard torque box, and ignores the cost:

    min_{x, u}  V(x, u) = sum_t sum_i 0.5 * dist(g_t,i(x_t, u_t), [g_lower, g_upper])^2
    s.t.        x_{t+1} = f_t(x_t, u_t),  u_lower <= u_t <= u_upper,  x_0 fixed

(rows in their own units: N, N m, rad, rad/s). It is solved by Box-FDDP
(:mod:`wbto.solvers.fddp`) with the Gauss-Newton Hessian ``G' D G`` of ``V`` (``D``: rows
outside their interval); the regularisation of the solver keeps the singular Hessian of ``V``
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
from .problem import ShootingProblem, StageModel, TerminalModel

VERDICTS = ("feasible", "infeasible", "inconclusive")


def _violation(g, lo, hi) -> np.ndarray:
    return np.maximum(g - hi, 0.0) + np.maximum(lo - g, 0.0)


def _excess(g, lo, hi) -> np.ndarray:
    """Signed distance outside the interval: ``g - clip(g, lo, hi)`` (nc,)."""
    return g - np.clip(g, lo, hi)


class ViolationStage(StageModel):
    """Running stage whose cost is ``0.5 |excess(g)|^2`` of its rows (masked by ``mask``);
    dynamics, derivatives and control box of ``stage``."""

    def __init__(self, stage, mask):
        self.inner, self.mask = stage, np.asarray(mask, bool)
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
        _gauss_newton(data, self._p(data.g) if self.inner.nc else np.zeros(0), self.nu)


class ViolationTerminal(TerminalModel):
    def __init__(self, terminal):
        self.inner = terminal
        self.nx, self.ndx = terminal.nx, terminal.ndx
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
        _gauss_newton(data, self._p(data.g) if self.inner.nc else np.zeros(0), 0)


def _gauss_newton(data, p, nu) -> None:
    """Replace the cost derivatives of ``data`` by those of ``0.5 |p|^2`` with ``p`` the excess
    of the rows: gradient ``G' p``, Gauss-Newton Hessian ``G' D G`` (``D``: rows with p != 0)."""
    ndx = data.Lx.shape[0]
    data.Lx, data.Lxx = np.zeros(ndx), np.zeros((ndx, ndx))
    data.Lu, data.Luu, data.Lxu = np.zeros(nu), np.zeros((nu, nu)), np.zeros((ndx, nu))
    act = p != 0.0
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


def _masks(problem, x0, u0) -> list:
    """(nc,) bool per stage: the rows that can be changed (all but the pure state rows of
    knot 0, which depend on the fixed ``x_0`` only)."""
    masks = [np.ones(st.nc, bool) for st in problem.stages]
    st0 = problem.stages[0]
    if st0.nc and st0.nu:
        d = st0.create_data()
        st0.calc(d, x0, u0)
        st0.calc_diff(d, x0, u0)
        masks[0] = np.any(d.Gu != 0.0, axis=1)
    elif st0.nc:
        masks[0] = np.zeros(st0.nc, bool)
    return masks


def violation_report(problem, xs, us, top: int = 10) -> dict:
    """Violation of every row of ``(xs, us)``: {max_violation, sum_violation, per_kind,
    violated_knots (sorted), worst: [[knot, kind, value], ...] (the ``top`` largest)}."""
    per_kind, rows = {}, []
    models = list(problem.stages) + [problem.terminal]
    for t, model in enumerate(models):
        if not model.nc:
            continue
        d = model.create_data()
        if t < problem.horizon:
            model.calc(d, xs[t], us[t])
        else:
            model.calc(d, xs[-1])
        v = _violation(np.asarray(d.g, float), model.g_lower, model.g_upper)
        for kind, value in zip(model.g_kinds, v):
            per_kind[kind] = max(per_kind.get(kind, 0.0), float(value))
            if value > 0.0:
                rows.append((float(value), t, kind))
    rows.sort(key=lambda r: (-r[0], r[1], r[2]))
    return {"max_violation": rows[0][0] if rows else 0.0,
            "sum_violation": float(sum(r[0] for r in rows)),
            "per_kind": dict(sorted(per_kind.items())),
            "violated_knots": sorted({r[1] for r in rows}),
            "worst": [[t, kind, value] for value, t, kind in rows[:top]]}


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
    masks = _masks(problem, xs[0], us[0])
    wrapped = ShootingProblem(problem.x0,
                              tuple(ViolationStage(st, m) for st, m in zip(problem.stages, masks)),
                              ViolationTerminal(problem.terminal), problem.state)
    start = violation_report(problem, xs, us)
    floor = 0.5 * s.violation_tolerance ** 2  # V below this: every row within the tolerance
    base = replace(s, verbose=False, stop_tolerance=1e-3 * floor,
                   reg_initial=max(s.al_inner_reg_initial, s.reg_min),
                   reg_min=max(s.reg_min, s.feasibility_reg_min), min_step=s.al_inner_min_step)
    iterations, rounds, stationary = 0, 0, False
    res = None
    value = _objective(wrapped, xs, us)
    start_closed = _max_gap(wrapped, xs, us) < s.gap_tolerance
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
    report = violation_report(problem, xs, us)
    gaps = _max_gap(wrapped, xs, us)
    closed = np.isfinite(gaps) and gaps < s.gap_tolerance
    fixed = _fixed_violation(problem, masks, xs[0], us[0])
    report["fixed_rows_violation"] = fixed
    if fixed > s.violation_tolerance:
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
            "start": start}


def _fixed_violation(problem, masks, x0, u0) -> float:
    """Largest violation of the rows that no control can change (pure state rows of knot 0)."""
    st = problem.stages[0]
    if not st.nc or masks[0].all():
        return 0.0
    d = st.create_data()
    st.calc(d, x0, u0)
    v = _violation(np.asarray(d.g, float), st.g_lower, st.g_upper)[~masks[0]]
    return float(v.max()) if v.size else 0.0


def _objective(problem, xs, us) -> float:
    """``V`` of the violation problem at ``(xs, us)`` (no gap term)."""
    total = 0.0
    for st, x, u in zip(problem.stages, xs, us):
        d = st.create_data()
        st.calc(d, x, u)
        total += d.cost
    d = problem.terminal.create_data()
    problem.terminal.calc(d, xs[-1])
    return float(total + d.cost)


def _max_gap(problem, xs, us) -> float:
    gap = float(np.max(np.abs(problem.state.difference(xs[0], problem.x0))))
    for st, x, u, xn in zip(problem.stages, xs, us, xs[1:]):
        d = st.create_data()
        st.calc(d, x, u)
        gap = max(gap, float(np.max(np.abs(problem.state.difference(xn, d.xnext)))))
    return gap
