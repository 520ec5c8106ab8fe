"""Constrained DDP with stagewise QPs solved by ProxQP (mode ``constrained``).

The algorithm follows the stagewise-QP constrained DDP of Xie, Liu and Hauser, "Differential
Dynamic Programming with Nonlinear Constraints" (ICRA 2017), on top of the control-limited,
feasibility-driven DDP of :mod:`wbto.solvers.fddp` (Tassa et al. 2014; Mastalli et al. 2020):

- **Backward pass.** At each knot the control step solves the QP

      min_du  0.5 du' Quu du + Qu' du
      s.t.    lb - g <= Gu du <= ub - g                 (the knot's own constraints)
              lb' - h <= H (Fu du + f') <= ub' - h      (state constraints of the next knot
                                                         when it has no control, e.g. impacts)
              u_lower - u <= du <= u_upper - u          (torque box)

  with ProxQP (dense backend, box constraints handled natively). The feedback gains keep the
  strictly active rows active to first order: ``K = argmin 0.5 K'Quu K + K'Qux`` subject to
  ``A K = -A_x`` (KKT system of the active set). The value function is propagated along this
  closed-loop policy, ``Vx = Qx + K'Qu``, ``Vxx = Qxx + K'Quu K + K'Qux + Qux'K``.
- **Forward pass.** Nonlinear rollout ``u = u + alpha k + K (x_new ⊖ x)`` clamped to the torque
  box; the step is accepted by backtracking on the exact l1 merit function
  ``cost + nu * sum |violation|`` with ``nu`` above the largest QP multiplier.
- **Warm start.** The workflow starts the solve from the solution of the penalty formulation
  (Box-FDDP), whose trajectory is dynamically feasible; every full-step rollout stays feasible.
- **Cold start.** From a start with gaps or large violations (``globalisation``: ``auto``) an
  augmented-Lagrangian phase with Box-FDDP inner solves (:mod:`wbto.solvers.augmented`, the
  AL-iLQR outer loop of ALTRO, Howell et al. 2019) brings the trajectory close to the
  constrained optimum first; the iterations above then enforce the rows exactly.

Stopping criterion: all gaps below ``gap_tolerance``, the largest constraint violation below
``violation_tolerance`` and the dual infeasibility ``sum_k |Qu + C'z + z_box|^2`` (stationarity
of the stage Lagrangians with the QP multipliers) below ``stop_tolerance``. Status
``infeasible`` needs a certificate: stage QPs that are primal infeasible (checked by an LP when
ProxQP does not solve them) while the violation cannot be reduced; the result then names the
knots and constraint kinds concerned. A line search that stalls without such a certificate
raises the regularisation until it ends as ``diverged``. Faults as in :mod:`wbto.solvers.fddp`
(status ``numerical_failure``, :mod:`wbto.solvers.faults`), plus: non-finite stage-QP data or
solution, and an exception raised by ProxQP or the LP check (``where: stage_qp``).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from .faults import NUMERICAL_FAILURE, NumericalFailure, check_finite, check_settings
from .fddp import SETTINGS_CHECKED, BoxFDDP, SolverResult, SolverSettings
from .qp_backend import proxqp
from .augmented import augmented_lagrangian_phase
from .feasibility import minimum_violation
from .problem import row_violation

GLOBALISATIONS = ("auto", "augmented_lagrangian", "none")
AL_STOP_CRITERION = (
    "augmented Lagrangian (stagewise-QP solve from its point did not converge): all gaps < "
    "gap_tolerance, max constraint violation < violation_tolerance, projected gradient of the "
    "augmented Lagrangian sum_k |P(Qu_k)|^2 < stop_tolerance")

QP = proxqp.dense.QP
SOLVED = proxqp.QPSolverOutput.PROXQP_SOLVED

CONSTRAINED_STOP_CRITERION = (
    "feasible (all gaps < gap_tolerance), max constraint violation < violation_tolerance and "
    "sum_k |Qu_k + C_k' z_k + z_box,k|^2 < stop_tolerance")


@dataclass
class ConstrainedSettings(SolverSettings):
    violation_tolerance: float = 1e-6
    qp_tolerance: float = 1e-10
    qp_max_iterations: int = 200
    qp_max_inner_iterations: int = 100  # ProxQP's default (1500) took 13 s on one infeasible QP
    elastic_weight: float = 1e4  # l1 price of the slacks of an infeasible stage QP
    active_tolerance: float = 1e-9  # |z| above this: the row is strictly active
    merit_decrease: float = 1e-4
    penalty_initial: float = 1.0
    infeasible_patience: int = 5  # iterations without progress before `infeasible`
    # globalisation of a cold start (wbto.solvers.augmented): "auto" runs the augmented-
    # Lagrangian phase when the start has gaps or a violation above al_trigger_violation,
    # "augmented_lagrangian" always, "none" never
    globalisation: str = "auto"
    al_trigger_violation: float = 1.0
    al_penalty_initial: float = 10.0
    al_penalty_factor: float = 100.0
    al_penalty_max: float = 1e8
    al_decrease: float = 0.25
    al_violation_tolerance: float = 1e-3
    al_inner_tolerance_initial: float = 1e-2
    al_inner_tolerance_factor: float = 0.1
    al_inner_max_iterations: int = 500
    al_inner_reg_initial: float = 0.1  # Box-FDDP inner solves: the penalty mode's settings
    al_inner_min_step: float = 1e-3
    al_max_outer_iterations: int = 20
    al_stall_outer: int = 4  # outer iterations without halving the best violation: stop
    al_max_inner_total: int = 1500  # inner Box-FDDP iterations of the whole AL phase
    # certificate of infeasibility (wbto.solvers.feasibility): a solve that ends without
    # convergence and with a violation above violation_tolerance runs the minimum-violation solve
    certify_infeasibility: bool = True
    feasibility_max_iterations: int = 500
    feasibility_window: int = 100  # iterations per window (the stall is measured over one)
    feasibility_stationarity: float = 1e-6  # |grad V|^2 <= this * V: relatively stationary
    feasibility_stall: float = 1e-2  # V changed by less than this (relative) in that round
    feasibility_reg_min: float = 1e-8

    @classmethod
    def from_config(cls, cfg: dict) -> "ConstrainedSettings":
        base = SolverSettings.from_config(cfg)
        qp = cfg.get("qp", {})
        return cls(**base.__dict__,
                   violation_tolerance=float(cfg.get("violation_tolerance", 1e-6)),
                   qp_tolerance=float(qp.get("tolerance", 1e-10)),
                   qp_max_iterations=int(qp.get("max_iterations", 200)),
                   qp_max_inner_iterations=int(qp.get("max_inner_iterations", 100)),
                   elastic_weight=float(qp.get("elastic_weight", 1e4)),
                   **cls._al_from_config(cfg.get("globalisation", {})),
                   **cls._feasibility_from_config(cfg.get("infeasibility", {})))

    @classmethod
    def _feasibility_from_config(cls, g) -> dict:
        keys = {"certify": ("certify_infeasibility", bool),
                "max_iterations": ("feasibility_max_iterations", int),
                "window": ("feasibility_window", int),
                "stationarity": ("feasibility_stationarity", float),
                "stall": ("feasibility_stall", float),
                "reg_min": ("feasibility_reg_min", float)}
        return {name: typ(g[key]) for key, (name, typ) in keys.items() if key in g}

    @classmethod
    def _al_from_config(cls, g) -> dict:
        if isinstance(g, str):
            return {"globalisation": g}
        out = {"globalisation": str(g.get("method", cls.globalisation))}
        keys = {"trigger_violation": float, "penalty_initial": float, "penalty_factor": float,
                "penalty_max": float, "decrease": float, "violation_tolerance": float,
                "inner_tolerance_initial": float, "inner_tolerance_factor": float,
                "inner_max_iterations": int, "max_outer_iterations": int,
                "stall_outer": int, "max_inner_total": int,
                "inner_regularization": float, "inner_min_step": float}
        names = {"inner_regularization": "al_inner_reg_initial"}
        for key, typ in keys.items():
            if key in g:
                out[names.get(key, f"al_{key}")] = typ(g[key])
        return out


class ConstrainedFDDP(BoxFDDP):
    """Solver of a :class:`ShootingProblem` whose stages carry inequality constraints."""

    def __init__(self, problem, settings: ConstrainedSettings | None = None,
                 al_penalty_rows=None):
        """``al_penalty_rows``: optional start values of the AL penalty parameters per
        constraint row (one array per stage, then the terminal model), see
        :func:`wbto.solvers.augmented.augmented_lagrangian_phase`."""
        super().__init__(problem, settings or ConstrainedSettings())
        self.al_penalty_rows = al_penalty_rows
        self.timings["qp"] = 0.0
        self.qp_iterations = 0

    # ----- constraint bookkeeping ----------------------------------------------------------
    def _violation(self, datas, terminal_data) -> tuple:
        """(sum of violations, max violation, per-kind max) of stage data ``datas`` and the
        terminal data."""
        total, worst, kinds = 0.0, 0.0, {}
        models = self.problem.stages + (self.problem.terminal,)
        for stage, d in zip(models, list(datas) + [terminal_data]):
            if not stage.nc:
                continue
            v = row_violation(d.g, stage.g_lower, stage.g_upper)
            total += float(v.sum())
            worst = max(worst, float(v.max()))
            for kind, value in zip(stage.g_kinds, v):
                kinds[kind] = max(kinds.get(kind, 0.0), float(value))
        return total, worst, kinds

    @staticmethod
    def _state_rows(stage, data) -> np.ndarray:
        """(nc,) bool: rows that do not depend on the knot's control (pure state constraints)."""
        if stage.nu == 0:
            return np.ones(stage.nc, bool)
        return ~np.any(data.Gu != 0.0, axis=1)

    def _stage_rows(self, t, us, fs):
        """Constraint rows of the QP at knot ``t``: (Cu, Cx, lower, upper, kinds).

        The knot's own rows that depend on ``u_t``, and the pure state rows of knot ``t + 1``
        (for example joint bounds, the impulse conditions of an impact knot, or the terminal
        constraints of the last knot), expressed in
        ``du`` through the linearised dynamics ``dx' = Fx dx + Fu du + f'``.
        """
        stage, d = self.problem.stages[t], self.datas[t]
        Cu, Cx, lo, hi, kinds = [], [], [], [], []
        if stage.nc:
            own = ~self._state_rows(stage, d)
            if own.any():
                Cu.append(d.Gu[own])
                Cx.append(d.Gx[own])
                lo.append(stage.g_lower[own] - d.g[own])
                hi.append(stage.g_upper[own] - d.g[own])
                kinds += [kd for kd, o in zip(stage.g_kinds, own) if o]
        if t + 1 <= self.problem.horizon:
            nxt, dn = ((self.problem.stages[t + 1], self.datas[t + 1])
                       if t + 1 < self.problem.horizon
                       else (self.problem.terminal, self.terminal_data))
            if nxt.nc:
                rows = self._state_rows(nxt, dn)
                if rows.any():
                    H = dn.Gx[rows]
                    shift = H @ fs[t + 1]
                    Cu.append(H @ d.Fu)
                    Cx.append(H @ d.Fx)
                    lo.append(nxt.g_lower[rows] - dn.g[rows] - shift)
                    hi.append(nxt.g_upper[rows] - dn.g[rows] - shift)
                    kinds += [f"{kd}@knot{t + 1}" for kd, r in zip(nxt.g_kinds, rows) if r]
        if not Cu:
            return None
        return np.vstack(Cu), np.vstack(Cx), np.concatenate(lo), np.concatenate(hi), kinds

    def _proxqp(self, H, g, C, lo, hi, lb, ub, precondition):
        s = self.settings
        n, m = g.shape[0], 0 if C is None else C.shape[0]
        qp = QP(n, 0, m, True)
        qp.settings.eps_abs = s.qp_tolerance
        qp.settings.eps_rel = 0.0
        qp.settings.eps_primal_inf = 1e-14
        qp.settings.eps_dual_inf = 1e-14
        qp.settings.max_iter = s.qp_max_iterations
        qp.settings.max_iter_in = s.qp_max_inner_iterations
        qp.settings.verbose = False
        qp.init(H, g, None, None, C, lo, hi, lb, ub, compute_preconditioner=precondition)
        qp.solve()
        self.qp_iterations += int(qp.results.info.iter)
        return qp

    def _solve_qp(self, H, g, C, lo, hi, lb, ub):
        """Stage QP by ProxQP (dense, native box): returns (du, z_rows, z_box, status text).

        ProxQP's infeasibility test fired on small feasible QPs with its default thresholds
        (measured on the double integrator), so its thresholds are tight, a QP that is not
        solved is retried once without the preconditioner, and a QP still not solved is
        checked for primal feasibility by an LP (HiGHS): only that certificate makes the
        status ``PRIMAL_INFEASIBLE``. An infeasible QP is then solved in elastic mode: each row
        gets non-negative slacks with an l1 price ``elastic_weight``, so the step reduces the
        violation of the linearised rows as far as the torque box allows.
        """
        m = 0 if C is None else C.shape[0]
        for precondition in (True, False):
            qp = self._proxqp(H, g, C, lo, hi, lb, ub, precondition)
            if qp.results.info.status == SOLVED:
                z = np.array(qp.results.z)
                return np.array(qp.results.x), z[:m], z[m:], "SOLVED"
        status = str(qp.results.info.status)
        if m:
            n = g.shape[0]
            A_ub = np.vstack([C, -C])
            b_ub = np.concatenate([hi, -lo])
            keep = np.abs(b_ub) < 1e19
            lp = linprog(np.zeros(n), A_ub=A_ub[keep], b_ub=b_ub[keep],
                         bounds=list(zip(np.where(lb > -1e19, lb, None),
                                         np.where(ub < 1e19, ub, None))), method="highs")
            if lp.status == 2:
                status = "PRIMAL_INFEASIBLE (LP certificate)"
                w = self.settings.elastic_weight
                He = np.zeros((n + 2 * m, n + 2 * m))
                He[:n, :n] = H
                He[n:, n:] = 1e-8 * w * np.eye(2 * m)
                ge = np.concatenate([g, np.full(2 * m, w)])
                Ce = np.hstack([C, np.eye(m), -np.eye(m)])
                lbe = np.concatenate([lb, np.zeros(2 * m)])
                ube = np.concatenate([ub, np.full(2 * m, 1e20)])
                qe = self._proxqp(He, ge, Ce, lo, hi, lbe, ube, True)
                if qe.results.info.status == SOLVED:
                    z = np.array(qe.results.z)
                    return (np.array(qe.results.x)[:n], z[:m], z[m:m + n],
                            status + "; elastic step")
        z = np.array(qp.results.z)
        return np.array(qp.results.x), z[:m], z[m:], status

    # ----- backward pass ---------------------------------------------------------------------
    def _backward(self, us, fs, reg, feasible):
        t0 = time.perf_counter()
        s = self.settings
        N = self.problem.horizon
        Vx, Vxx = [None] * (N + 1), [None] * (N + 1)
        k, K = [None] * N, [None] * N
        self.multipliers = [None] * N
        self.qp_failures = []
        td = self.terminal_data
        Vxx[N], Vx[N] = td.Lxx.copy(), td.Lx.copy()
        if not feasible:
            Vx[N] = Vx[N] + Vxx[N] @ fs[N]
        dg = dq = stop = 0.0
        zmax = 0.0
        tqp = 0.0
        for t in range(N - 1, -1, -1):
            d = self.datas[t]
            ndx = d.Fx.shape[0]
            Vxx_reg = Vxx[t + 1] + reg * np.eye(ndx)
            Qx = d.Lx + d.Fx.T @ Vx[t + 1]
            Qxx = d.Lxx + d.Fx.T @ Vxx_reg @ d.Fx
            nu = d.Lu.shape[0]
            if nu == 0:
                Vx[t], Vxx[t] = Qx, 0.5 * (Qxx + Qxx.T)
                k[t], K[t] = np.zeros(0), np.zeros((0, ndx))
            else:
                Qu = d.Lu + d.Fu.T @ Vx[t + 1]
                Quu = d.Luu + d.Fu.T @ Vxx_reg @ d.Fu + reg * np.eye(nu)
                Qux = d.Lxu.T + d.Fu.T @ Vxx_reg @ d.Fx
                Quu = 0.5 * (Quu + Quu.T)
                check_finite("backward", t, Qu=Qu, Quu=Quu, Qux=Qux)
                try:
                    np.linalg.cholesky(Quu)  # raises LinAlgError when not positive definite
                except np.linalg.LinAlgError:
                    self.last_failure = (t, "Cholesky factorisation of Quu failed")
                    raise
                rows = self._stage_rows(t, us, fs)
                lb, ub = self.lower[t] - us[t], self.upper[t] - us[t]
                lb, ub = np.minimum(lb, 0.0), np.maximum(ub, 0.0)
                m = 0 if rows is None else rows[0].shape[0]
                q0 = time.perf_counter()
                big = 1e20
                lbq = np.where(np.isfinite(lb), lb, -big)
                ubq = np.where(np.isfinite(ub), ub, big)
                lbq[np.isnan(lb)] = np.nan  # NaN bounds stay NaN: reported below
                ubq[np.isnan(ub)] = np.nan
                try:
                    if m:
                        Cu, Cx, lo, hi, kinds = rows
                        check_finite("stage_qp", t, Cu=Cu, Cx=Cx, g_lower=lo[~np.isinf(lo)],
                                     g_upper=hi[~np.isinf(hi)])
                        lo = np.where(np.isfinite(lo), lo, -big)
                        hi = np.where(np.isfinite(hi), hi, big)
                        check_finite("stage_qp", t, u_lower=lbq, u_upper=ubq)
                        kt, zc, zb, status = self._solve_qp(Quu, Qu, Cu, lo, hi, lbq, ubq)
                    else:
                        check_finite("stage_qp", t, u_lower=lbq, u_upper=ubq)
                        kt, zc, zb, status = self._solve_qp(Quu, Qu, None, None, None, lbq,
                                                            ubq)
                except NumericalFailure:
                    raise
                except Exception as err:  # ProxQP (C++), HiGHS: a fault, not a traceback
                    raise NumericalFailure("stage_qp", t, [], f"stage QP at knot {t} raised "
                                           f"{type(err).__name__}: {err}") from None
                check_finite("stage_qp", t, du=kt, z=zc, z_box=zb)
                tqp += time.perf_counter() - q0
                if status != "SOLVED":
                    self.qp_failures.append((t, status, rows[4] if m else []))
                z = np.concatenate([zc, zb])
                self.multipliers[t] = z
                zmax = max(zmax, float(np.abs(z).max()) if z.size else 0.0)
                # feedback on the strictly active set
                A_rows, Ax_rows = [], []
                if m:
                    act = np.abs(zc) > s.active_tolerance
                    if act.any():
                        A_rows.append(Cu[act])
                        Ax_rows.append(Cx[act])
                actb = np.abs(zb) > s.active_tolerance
                if actb.any():
                    A_rows.append(np.eye(nu)[actb])
                    Ax_rows.append(np.zeros((int(actb.sum()), ndx)))
                if A_rows:
                    A = np.vstack(A_rows)
                    Ax = np.vstack(Ax_rows)
                    na = A.shape[0]
                    KKT = np.block([[Quu, A.T], [A, np.zeros((na, na))]])
                    rhs = np.vstack([-Qux, -Ax])
                    Kt = np.linalg.lstsq(KKT, rhs, rcond=None)[0][:nu]
                else:
                    Kt = -np.linalg.solve(Quu, Qux)
                check_finite("backward", t, K=Kt)
                k[t], K[t] = kt, Kt
                Vx[t] = Qx + Kt.T @ Qu
                Vxx_t = Qxx + Kt.T @ Quu @ Kt + Kt.T @ Qux + Qux.T @ Kt
                Vxx[t] = 0.5 * (Vxx_t + Vxx_t.T)
                dg += Qu @ kt
                dq += kt @ Quu @ kt
                grad = Qu + zb + (Cu.T @ zc if m else 0.0)
                stop += float(grad @ grad)
            if not (np.all(np.isfinite(Vx[t])) and np.all(np.isfinite(Vxx[t]))):
                self.last_failure = (t, "non-finite value function (Vx, Vxx)")
                raise np.linalg.LinAlgError("non-finite value function")
            if not feasible:
                Vx[t] = Vx[t] + Vxx[t] @ fs[t]
        self.zmax = zmax
        self.timings["qp"] += tqp
        self.timings["backward"] += time.perf_counter() - t0
        return Vx, Vxx, k, K, dg, dq, stop

    # ----- main loop -----------------------------------------------------------------------------
    def solve(self, xs_init=None, us_init=None, callback=None) -> SolverResult:
        s = self.settings
        prob = self.problem
        self.diagnostics = {}
        self.last_failure, self.trial_fault = (None, "rejected steps"), None
        self.qp_failures = []
        self.al_phase = None
        self._restored = False
        start = time.perf_counter()
        try:
            check_settings(s, SETTINGS_CHECKED + ("violation_tolerance", "qp_tolerance",
                                                  "elastic_weight", "active_tolerance"))
            xs, us, cost, fs, max_gap, feasible = self._start(xs_init, us_init)
            viol_sum, viol_max, _ = self._violation(self.datas, self.terminal_data)
            check_finite("initial", None, constraints=viol_sum)
            if s.globalisation not in GLOBALISATIONS:
                raise ValueError(f"globalisation: '{s.globalisation}' is not allowed "
                                 f"(allowed: {list(GLOBALISATIONS)})")
            al = None
            self._log = (lambda e: print(  # noqa: E731  AL progress, one line per outer iteration
                f"[constrained/AL] outer {e['outer']:3d} inner {e['inner_status']} "
                f"({e['inner_iterations']} it) cost {e['cost']:.6e} viol "
                f"{e['max_violation']:.2e} gap {e['max_gap']:.1e} "
                f"rho_max {e['max_rho']:.1e}", file=sys.stderr, flush=True)) if s.verbose else None
            if s.globalisation == "augmented_lagrangian" or (
                    s.globalisation == "auto" and (not feasible
                                                   or viol_max > s.al_trigger_violation)):
                al = augmented_lagrangian_phase(prob, s, xs, us, self._log,
                                                rho_rows=self.al_penalty_rows)
                self.al_phase = {k: al[k] for k in ("status", "outer", "inner_iterations",
                                                    "max_violation", "time_s", "history")}
                self.timings["al_phase"] = al["time_s"]
                xs, us, cost, fs, max_gap, feasible = self._start(al["xs"], al["us"])
                viol_sum, viol_max, _ = self._violation(self.datas, self.terminal_data)
                check_finite("initial", None, constraints=viol_sum)
        except NumericalFailure as err:
            xs, us = self._guess_as_given(xs_init, us_init)
            self.timings["total"] = time.perf_counter() - start
            result = SolverResult(
                status=NUMERICAL_FAILURE, xs=xs, us=us,
                K=[np.zeros((st.nu, st.ndx)) for st in prob.stages],
                k=[np.zeros(st.nu) for st in prob.stages], iterations=0, cost=float("nan"),
                stop=float("nan"), max_gap=float("nan"), timings=dict(self.timings),
                message=err.text, diagnostics=err.diagnostics(0))
            result.max_violation = float("nan")
            result.violation_per_kind = {}
            result.dual_infeasibility = float("nan")
            result.qp_iterations = self.qp_iterations
            return result
        try:
            result = self._solve(xs, us, cost, fs, max_gap, feasible, viol_sum, viol_max, start,
                                 callback)
            if self.al_phase is not None and result.status != "converged" and \
                    al["status"] == "converged":
                result = self._al_final(al, result, start)
            else:
                result = self._rescue(result, start)
            result = self._certify(result, start, callback)
            if result.status == "stalled":  # no verdict: the stall ends as `diverged`
                result.status = "diverged"
            return result
        except NumericalFailure as err:  # raised with the iterate of the last accepted step
            res = self._failed
            res.status, res.message = NUMERICAL_FAILURE, err.text
            res.diagnostics = err.diagnostics(res.iterations)
            self.timings["total"] = time.perf_counter() - start
            res.timings = dict(self.timings)
            return res

    def _rescue(self, result, start):
        """A feasible point (violation and gaps within tolerance) where the stagewise
        iterations stall (``diverged``/``max_iterations``; such a fixed point need not be a KKT
        point of the whole problem when a pure state row is active, see docs/solver.md): the
        AL iterations from there, returned when they converge."""
        s = self.settings
        if result.status in ("diverged", "max_iterations") and \
                result.max_violation <= s.violation_tolerance and \
                result.max_gap < s.gap_tolerance and self._has_rows():
            return self._al_final({"xs": result.xs, "us": result.us}, result, start)
        return result

    def _has_rows(self) -> bool:
        return any(st.nc for st in self.problem.stages) or bool(self.problem.terminal.nc)

    def _certify(self, result, start, callback):
        """A solve that ended without convergence with a violation above
        ``violation_tolerance`` (or stalled on infeasible stage QPs): minimum-violation solve
        (:mod:`wbto.solvers.feasibility`) from its end point. ``infeasible`` only when that
        solve reaches a stationary point of the violation that is still positive; a feasible
        point found there restarts the stagewise iterations once (restoration); otherwise the
        status stays (``solve`` turns a remaining stall into ``diverged``). The verdict is in
        ``result.feasibility``."""
        s = self.settings
        stalled = result.status == "stalled"
        if not s.certify_infeasibility or result.status in ("converged", NUMERICAL_FAILURE) \
                or (not stalled and result.max_violation <= s.violation_tolerance):
            return result
        if s.verbose:
            print(f"[constrained] {result.status} with violation {result.max_violation:.2e}: "
                  f"minimum-violation solve", file=sys.stderr, flush=True)
        mv = minimum_violation(self.problem, s, result.xs, result.us)
        self.timings["feasibility"] = self.timings.get("feasibility", 0.0) + mv["time_s"]
        summary = {k: mv[k] for k in ("verdict", "iterations", "rounds", "status", "stop",
                                      "objective", "max_gap", "time_s")}
        summary["minimum_violation"] = mv["report"]
        summary["start_violation"] = mv["start"]["max_violation"]
        summary["solver_status"] = "stalled" if stalled else result.status
        if s.verbose:
            print(f"[constrained] minimum-violation solve: {mv['verdict']} "
                  f"({mv['iterations']} it, violation {mv['report']['max_violation']:.3e})",
                  file=sys.stderr, flush=True)
        if mv["verdict"] == "feasible" and not self._restored:
            self._restored = True
            xs, us, cost, fs, max_gap, feasible = self._start(mv["xs"], mv["us"])
            viol_sum, viol_max, _ = self._violation(self.datas, self.terminal_data)
            history = result.history
            new = self._solve(xs, us, cost, fs, max_gap, feasible, viol_sum, viol_max, start,
                              callback)
            new = self._rescue(new, start)
            new.history = history + new.history
            new.iterations += result.iterations
            new.feasibility = dict(summary, restored=True)
            return new
        result.feasibility = summary
        if mv["verdict"] == "infeasible":
            rep = mv["report"]
            result.status = "infeasible"
            result.message = (
                f"the constraints cannot be met: the minimum-violation solve converged to a "
                f"stationary point of the violation with max violation "
                f"{rep['max_violation']:.3e} (per kind {rep['per_kind']}) at knots "
                f"{rep['violated_knots']}")
            result.diagnostics = {**(result.diagnostics or {}), "minimum_violation": rep,
                                  "violation_per_kind": rep["per_kind"],
                                  "kinds_violated": sorted(k for k, v in rep["per_kind"].items()
                                                           if v > s.violation_tolerance)}
        elif stalled:
            result.message = (result.message + "; the minimum-violation solve was inconclusive "
                              f"({mv['status']}, violation {mv['report']['max_violation']:.3e})")
        self.timings["total"] = time.perf_counter() - start
        result.timings = dict(self.timings)
        return result

    def _al_final(self, al, polish, start):
        """The stagewise-QP solve from the AL point did not converge (its fixed points need not
        be KKT points when a pure state row and the torque box are active at the same knot, see
        docs/solver.md): continue the AL phase from its own point and multipliers down to
        ``violation_tolerance`` with the inner solve converged to ``stop_tolerance``. Returns
        that result when it converges, else the stagewise one."""
        s = self.settings
        fin = augmented_lagrangian_phase(self.problem, s, al["xs"], al["us"], self._log,
                                         mult=al.get("multipliers"), final=True,
                                         rho_rows=self.al_penalty_rows)
        if self.al_phase is None:  # no AL phase before: the stagewise solve started warm
            self.al_phase = {"status": "not_run", "outer": 0, "inner_iterations": 0,
                             "max_violation": float("nan"), "time_s": 0.0, "history": []}
        self.al_phase["history"] = self.al_phase["history"] + fin["history"]
        self.al_phase["outer"] += fin["outer"]
        self.al_phase["inner_iterations"] += fin["inner_iterations"]
        self.al_phase["time_s"] += fin["time_s"]
        self.al_phase["polish_status"] = polish.status
        self.timings["al_phase"] = self.al_phase["time_s"]
        if fin["status"] != "converged":
            self.al_phase["final_status"] = fin["status"]
            polish.al_phase = self.al_phase
            self.timings["total"] = time.perf_counter() - start
            polish.timings = dict(self.timings)
            return polish
        self.al_phase["status"] = self.al_phase["final_status"] = "converged"
        xs, us = fin["xs"], fin["us"]
        cost = self._calc(xs, us, self.datas, self.terminal_data)
        fs = self._gaps(xs)
        max_gap = max(float(np.max(np.abs(f))) for f in fs)
        _, viol_max, per_kind = self._violation(self.datas, self.terminal_data)
        self.timings["total"] = time.perf_counter() - start
        result = SolverResult(status="converged", xs=xs, us=us, K=fin["K"], k=fin["k"],
                              iterations=polish.iterations, cost=float(cost),
                              stop=float(fin["stop"]), max_gap=max_gap,
                              timings=dict(self.timings), history=polish.history,
                              message=AL_STOP_CRITERION)
        result.max_violation = viol_max
        result.violation_per_kind = per_kind
        result.dual_infeasibility = float(np.sqrt(max(fin["stop"], 0.0)))
        result.qp_iterations = self.qp_iterations
        result.diagnostics = {}
        result.al_phase = self.al_phase
        return result

    def _solve(self, xs, us, cost, fs, max_gap, feasible, viol_sum, viol_max, start, callback):
        s = self.settings
        prob = self.problem
        reg = s.reg_initial
        nu_merit = s.penalty_initial
        history, status, message = [], "max_iterations", ""
        stop = np.inf
        k = [np.zeros(st.nu) for st in prob.stages]
        K = [np.zeros((st.nu, st.ndx)) for st in prob.stages]
        stalled = 0
        need_diff = True
        it = 0
        per_kind = self._violation(self.datas, self.terminal_data)[2]

        def snapshot():  # the result if a NumericalFailure interrupts this iteration
            r = SolverResult(status=NUMERICAL_FAILURE, xs=xs, us=us, K=K, k=k, iterations=it,
                             cost=float(cost), stop=float(stop), max_gap=float(max_gap),
                             timings={}, history=history)
            r.max_violation = viol_max
            r.violation_per_kind = dict(per_kind)
            r.dual_infeasibility = float(np.sqrt(stop)) if np.isfinite(stop) else float("inf")
            r.qp_iterations = self.qp_iterations
            return r

        for it in range(1, s.max_iterations + 1):
            self._failed = snapshot()
            qp_before = self.qp_iterations
            if need_diff:
                self._calc_diff(xs, us)
            try:
                Vx, Vxx, k, K, dg, dq, stop = self._backward(us, fs, reg, feasible)
            except np.linalg.LinAlgError:
                reg = reg * s.reg_increase
                if reg > s.reg_max:
                    status, message = "diverged", "regularisation exceeded its maximum"
                    self.diagnostics = self._diverged_diagnostics(it)
                    break
                need_diff = False
                continue
            check_finite("backward", None, stop=stop, dg=dg)
            if feasible and viol_max < s.violation_tolerance and stop < s.stop_tolerance:
                status, message = "converged", CONSTRAINED_STOP_CRITERION
                it -= 1
                break
            nu_merit = max(nu_merit, 2.0 * self.zmax)
            merit = cost + nu_merit * viol_sum
            slope = dg - nu_merit * viol_sum  # directional derivative of the l1 merit at 0
            alpha, accepted = 1.0, False
            while alpha >= s.min_step:
                with np.errstate(all="ignore"):  # diverging trials are rejected below
                    xs_try, us_try, cost_try = self._forward(xs, us, fs, k, K, alpha)
                if xs_try is not None and np.isfinite(cost_try):
                    vs_try, vm_try, vk_try = self._violation(self.try_datas, self.try_terminal)
                    merit_try = cost_try + nu_merit * vs_try
                    if merit_try <= merit + s.merit_decrease * alpha * min(slope, 0.0) or (
                            slope > -1e-12 and merit_try <= merit + 1e-12 * (1 + abs(merit))):
                        accepted = True
                        break
                alpha *= s.step_factor
            if accepted:
                xs, us, fs, max_gap, feasible = self._accept(xs_try, us_try, alpha, feasible)
                progress = merit - merit_try
                cost, viol_sum, viol_max, per_kind = cost_try, vs_try, vm_try, vk_try
                need_diff = True
                stalled = 0 if progress > 1e-12 * (1 + abs(merit)) else stalled + 1
            else:
                need_diff = False
                stalled += 1
            reg = self._update_regularization(reg, alpha, accepted)
            entry = dict(iteration=it, cost=float(cost),
                         merit=float(cost + nu_merit * viol_sum), stop=float(stop),
                         dual_infeasibility=float(np.sqrt(max(stop, 0.0))),
                         step=float(alpha if accepted else 0.0), reg=float(reg),
                         max_gap=float(max_gap), max_violation=float(viol_max),
                         violation_per_kind={k: float(v) for k, v in sorted(per_kind.items())},
                         merit_weight=float(nu_merit), qp_failures=len(self.qp_failures),
                         qp_iterations=int(self.qp_iterations - qp_before))
            history.append(entry)
            if s.verbose:
                worst = max(per_kind, key=per_kind.get) if per_kind else "-"
                print(f"[constrained] iter {it:4d} cost {cost:.6e} merit {entry['merit']:.6e} "
                      f"viol {viol_max:.2e} ({worst}) dual {entry['dual_infeasibility']:.2e} "
                      f"step {entry['step']:.4f} reg {reg:.1e} gap {max_gap:.1e} "
                      f"qp-it {entry['qp_iterations']} qp-fail {len(self.qp_failures)}",
                      file=sys.stderr, flush=True)
            if callback is not None:
                callback(entry)
            # `infeasible` needs ProxQP's certificate: stage QPs primal infeasible while the
            # violation cannot be reduced. A stall without it ends as `diverged` (reg > max).
            infeasible_qp = bool(self.qp_failures) and all(
                "INFEASIBLE" in f[1] for f in self.qp_failures)
            if infeasible_qp and viol_max > s.violation_tolerance and \
                    stalled >= s.infeasible_patience:
                status = "stalled"  # decided by the minimum-violation solve (_certify)
                break
            if reg > s.reg_max:
                status, message = "diverged", "regularisation exceeded its maximum"
                self.last_failure = (None, "rejected steps")
                self.diagnostics = self._diverged_diagnostics(it)
                break
        else:
            message = f"no convergence within {s.max_iterations} iterations"
        _, viol_max, per_kind = self._violation(self.datas, self.terminal_data)
        if status == "stalled":
            where = sorted({(t, kk) for t, _, kinds in self.qp_failures for kk in kinds})
            knots = sorted({t for t, *_ in self.qp_failures})
            message = (f"no progress with stage QPs primal infeasible at knots "
                       f"{knots}; largest violation per kind {per_kind}")
            self.diagnostics = {**self.diagnostics, "qp_failures": [[t, st, list(kinds)] for t, st, kinds in
                                                self.qp_failures],
                                "violation_per_kind": per_kind,
                                "kinds_at_infeasible_knots": sorted({kk for _, kk in where})}
        self.timings["total"] = time.perf_counter() - start
        result = SolverResult(status=status, xs=xs, us=us, K=K, k=k, iterations=it,
                              cost=float(cost), stop=float(stop), max_gap=float(max_gap),
                              timings=dict(self.timings), history=history, message=message)
        result.max_violation = viol_max
        result.violation_per_kind = per_kind
        result.dual_infeasibility = float(np.sqrt(stop)) if np.isfinite(stop) else float("inf")
        result.qp_iterations = self.qp_iterations
        result.diagnostics = self.diagnostics
        result.al_phase = self.al_phase
        return result
