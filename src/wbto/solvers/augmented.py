"""Augmented-Lagrangian globalisation of mode ``constrained`` for cold starts (issue 8).

The outer loop of AL-iLQR (B. Howell, T. Lew, Z. Manchester, "ALTRO: A Fast Solver for
Constrained Trajectory Optimization", IROS 2019) around Box-FDDP (:mod:`wbto.solvers.fddp`):
every constraint row ``g_lower <= g(x, u) <= g_upper`` of a stage (and of the terminal model)
gets a multiplier ``lambda`` and a penalty parameter ``rho``, and enters the cost through the
Powell-Hestenes-Rockafellar term

    psi(g) = rho/2 * dist(g + lambda/rho, [g_lower, g_upper])^2 - lambda^2 / (2 rho)

(summed over rows) with the Gauss-Newton Hessian ``rho G' D G`` (``D`` selects the rows whose
shifted value ``g + lambda/rho`` is outside its interval, and every equality row: there the term
is the smooth ``rho/2 (g + lambda/rho - c)^2``). The torque box stays a hard box in
the inner solver's stage QPs. After an inner solve: first-order multiplier update
``lambda <- rho (w - clip(w, g_lower, g_upper))``, ``w = g + lambda/rho``, and ``rho <- factor
rho`` on the rows whose violation did not fall below ``decrease`` times their previous one.

The stagewise-QP solver (:class:`wbto.solvers.constrained.ConstrainedFDDP`) then starts from the
AL solution and enforces the rows exactly (ALTRO's second, "projection" phase).
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from .fddp import BoxFDDP
from .problem import (ShootingProblem, StageModel, TerminalModel, changeable_rows,
                      row_violation)


class Multipliers:
    """Multipliers ``lam[i]`` and penalty parameters ``rho[i]`` of model ``i`` (``N`` = terminal);
    ``mask[i]`` selects the rows that take part (pure state rows of knot 0 do not: ``x_0`` is
    fixed)."""

    def __init__(self, models, rho0: float, rows=None):
        self.lo = [np.asarray(m.g_lower, float) for m in models]
        self.hi = [np.asarray(m.g_upper, float) for m in models]
        self.lam = [np.zeros(m.nc) for m in models]
        self.rho = [np.full(m.nc, float(rho0)) for m in models]
        if rows is not None:  # per-row start values; rows <= 0 keep rho0
            self.rho = [np.where(np.asarray(r, float) > 0.0, np.asarray(r, float), rho)
                        for r, rho in zip(rows, self.rho)]
        self.mask = [np.ones(m.nc, bool) for m in models]
        # equality rows (g_lower = g_upper): dist(w, {c})^2 = (w - c)^2 is smooth, its
        # Gauss-Newton Hessian is rho G'G also where w = c (as the penalty mode's weighted
        # quadratic); only an inequality row is inactive at its bound
        self.eq = [lo == hi for lo, hi in zip(self.lo, self.hi)]

    def shifted(self, i, g):
        """(excess p = w - clip(w), rows in the Hessian) with ``w = g + lam/rho``: the rows
        outside their interval and every equality row."""
        w = g + self.lam[i] / self.rho[i]
        p = w - np.clip(w, self.lo[i], self.hi[i])
        p = np.where(self.mask[i], p, 0.0)
        return p, ((p != 0.0) | self.eq[i]) & self.mask[i]

    def value_lower_bound(self, i) -> float:
        """The smallest value :meth:`value` can take for model ``i``: ``-sum lam^2 / (2 rho)``
        (at ``p = 0``), a constant for fixed multipliers."""
        lam = np.where(self.mask[i], self.lam[i], 0.0)
        return float(-0.5 * np.sum(lam * lam / self.rho[i]))

    def value(self, i, g) -> float:
        p, _ = self.shifted(i, g)
        rho, lam = self.rho[i], np.where(self.mask[i], self.lam[i], 0.0)
        return float(0.5 * np.sum(rho * p * p) - 0.5 * np.sum(lam * lam / rho))

    def add_derivatives(self, i, data, with_u=True) -> None:
        p, act = self.shifted(i, data.g)
        if not act.any():
            return
        rho = self.rho[i]
        c = rho * p
        Gx = data.Gx
        W = (rho * act)[:, None]
        data.Lx = data.Lx + Gx.T @ c
        data.Lxx = data.Lxx + Gx.T @ (W * Gx)
        if with_u and data.Gu.shape[1]:
            Gu = data.Gu
            data.Lu = data.Lu + Gu.T @ c
            data.Luu = data.Luu + Gu.T @ (W * Gu)
            data.Lxu = data.Lxu + Gx.T @ (W * Gu)


class ALStage(StageModel):
    """Running stage ``i`` of a problem with its constraint rows moved into the AL cost."""

    def __init__(self, stage, i: int, mult: Multipliers):
        self.inner, self.i, self.mult = stage, i, mult
        self.nx, self.ndx, self.nu = stage.nx, stage.ndx, stage.nu
        self.nc = 0
        self.set_control_bounds(stage.u_lower, stage.u_upper)

    def create_data(self):
        return self.inner.create_data()

    def cost_lower_bound(self) -> float:
        bound = self.inner.cost_lower_bound()
        return bound + self.mult.value_lower_bound(self.i) if self.inner.nc else bound

    def calc(self, data, x, u):
        self.inner.calc(data, x, u)
        if self.inner.nc:
            data.cost = data.cost + self.mult.value(self.i, data.g)

    def calc_diff(self, data, x, u):
        self.inner.calc_diff(data, x, u)
        if self.inner.nc:
            self.mult.add_derivatives(self.i, data)


class ALTerminal(TerminalModel):
    def __init__(self, terminal, i: int, mult: Multipliers):
        self.inner, self.i, self.mult = terminal, i, mult
        self.nx, self.ndx = terminal.nx, terminal.ndx
        self.nc = 0

    def create_data(self):
        return self.inner.create_data()

    def cost_lower_bound(self) -> float:
        bound = self.inner.cost_lower_bound()
        return bound + self.mult.value_lower_bound(self.i) if self.inner.nc else bound

    def calc(self, data, x):
        self.inner.calc(data, x)
        if self.inner.nc:
            data.cost = data.cost + self.mult.value(self.i, data.g)

    def calc_diff(self, data, x):
        self.inner.calc_diff(data, x)
        if self.inner.nc:
            self.mult.add_derivatives(self.i, data, with_u=False)


def constraint_values(problem, xs, us) -> list:
    """``g`` of every model (stages, then terminal) at ``(xs, us)`` and, for knot 0, the mask of
    the rows that depend on the control."""
    gs = []
    for st, x, u in zip(problem.stages, xs, us):
        d = st.create_data()
        st.calc(d, x, u)
        gs.append(np.asarray(d.g, float) if st.nc else np.zeros(0))
    d = problem.terminal.create_data()
    problem.terminal.calc(d, xs[-1])
    gs.append(np.asarray(d.g, float) if problem.terminal.nc else np.zeros(0))
    return gs


def augmented_lagrangian_phase(problem: ShootingProblem, settings, xs, us, log=None,
                               mult=None, final=False, rho_rows=None) -> dict:
    """Outer AL loop with Box-FDDP inner solves from ``(xs, us)``.

    ``settings`` is a :class:`ConstrainedSettings`; the AL settings are its ``al_*`` fields.
    ``rho_rows`` (one array per model, stages then terminal) are start values of ``rho`` per
    row (e.g. the weights of the penalty formulation), else ``al_penalty_initial``. The phase ends when the violation is below ``al_violation_tolerance``; with ``final`` (a
    continuation with the multipliers ``mult`` of an earlier phase) below
    ``violation_tolerance`` with the last inner solve converged to ``stop_tolerance``
    (stationarity of the augmented Lagrangian, i.e. of the Lagrangian with the updated
    multipliers). Returns {xs, us, K, k, outer, inner_iterations, max_violation, stop, time_s,
    history, status, multipliers}.
    """
    s = settings
    t0 = time.perf_counter()
    models = list(problem.stages) + [problem.terminal]
    if mult is None:  # pure state rows of knot 0: x_0 is fixed, they cannot be changed
        mult = Multipliers(models, s.al_penalty_initial, rho_rows)
        mult.mask[0] = changeable_rows(problem, xs[0], us[0])[0]
    wrapped = ShootingProblem(problem.x0,
                              tuple(ALStage(st, i, mult) for i, st in enumerate(problem.stages)),
                              ALTerminal(problem.terminal, problem.horizon, mult), problem.state)
    tol = s.stop_tolerance if final else s.al_inner_tolerance_initial
    vtol = s.violation_tolerance if final else s.al_violation_tolerance
    prev = None
    res = None
    best, stagnant = np.inf, 0
    history, inner_total = [], 0
    status = "max_outer_iterations"
    xs, us = list(xs), list(us)
    for outer in range(1, s.al_max_outer_iterations + 1):
        inner = replace(s, stop_tolerance=max(tol, s.stop_tolerance),
                        max_iterations=s.al_inner_max_iterations, verbose=False,
                        reg_initial=max(s.al_inner_reg_initial, s.reg_min),
                        min_step=s.al_inner_min_step)
        res = BoxFDDP(wrapped, inner).solve(xs, us)
        inner_total += res.iterations
        if res.status == "numerical_failure" or not np.isfinite(res.cost):
            status = "numerical_failure"
            break
        xs, us = res.xs, res.us
        gs = constraint_values(problem, xs, us)
        viol = [np.where(mult.mask[i], row_violation(g, mult.lo[i], mult.hi[i]), 0.0)
                for i, g in enumerate(gs)]
        vmax = max((float(v.max()) for v in viol if v.size), default=0.0)
        entry = dict(outer=outer, inner_status=res.status, inner_iterations=res.iterations,
                     cost=float(res.cost), max_violation=vmax, max_gap=float(res.max_gap),
                     max_rho=max((float(r.max()) for r in mult.rho if r.size), default=0.0))
        history.append(entry)
        if log is not None:
            log(entry)
        if vmax <= vtol and res.max_gap < s.gap_tolerance and (
                not final or res.status == "converged"):
            status = "converged"
            break
        # stagnation: the violation has not halved against the best one for al_stall_outer
        # outer iterations (an infeasible problem never converges here; the minimum-violation
        # solve of the constrained solver decides), or the inner budget is spent
        if vmax < 0.5 * best:
            best, stagnant = vmax, 0
        else:
            stagnant += 1
        if stagnant >= s.al_stall_outer:
            status = "stalled"
            break
        if inner_total >= s.al_max_inner_total:
            status = "inner_budget"
            break
        for i, g in enumerate(gs):  # multiplier update, then penalty increase where stalled
            if not g.size:
                continue
            p, _ = mult.shifted(i, g)
            mult.lam[i] = mult.rho[i] * p
            # a row that started below al_penalty_initial (no weight in the penalty
            # formulation, e.g. the touchdown orientation of a cold start) and is violated gets
            # al_penalty_initial: growing from 1e-12 by al_penalty_factor per stalled outer
            # iteration took longer than the stall test allows (measured: a cold walk of the thesis
            # stalled at 7.8e-3 on those rows)
            mult.rho[i] = np.where(viol[i] > vtol, np.maximum(mult.rho[i], s.al_penalty_initial),
                                   mult.rho[i])
            if prev is not None:
                stall = viol[i] > s.al_decrease * prev[i]
                mult.rho[i] = np.where(stall & (viol[i] > vtol),
                                       np.minimum(mult.rho[i] * s.al_penalty_factor,
                                                  s.al_penalty_max), mult.rho[i])
        prev = viol
        tol = max(tol * s.al_inner_tolerance_factor, s.stop_tolerance)
    return {"xs": xs, "us": us, "outer": len(history), "inner_iterations": inner_total,
            "K": res.K if res else None, "k": res.k if res else None,
            "stop": float(res.stop) if res else float("nan"),
            "max_violation": history[-1]["max_violation"] if history else float("nan"),
            "time_s": time.perf_counter() - t0, "history": history, "status": status,
            "multipliers": mult}
