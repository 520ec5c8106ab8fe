"""Whole-horizon SQP for mode ``constrained`` (issue 27): every iteration is one QP over all
knots, and the stopping test is the KKT residual of the whole problem.

The problem (:mod:`wbto.solvers.problem`): ``min sum_k l_k(x_k, u_k) + l_N(x_N)`` subject to the
dynamics, the torque box and the rows ``g_lower <= g_k(x_k, u_k) <= g_upper`` of every knot
(equalities where ``g_lower = g_upper``), state rows at any knot included.

- **The QP** of an iteration: the Gauss-Newton Hessians of the knots (``Lxx``, ``Lxu``,
  ``Luu``), the linearised dynamics with their gaps, every row linearised, the torque box hard,
  and an l1-priced elastic slack per row (Sl1QP, R. Fletcher, "An l1 penalty method for
  nonlinear constraints", 1985). It is solved exactly by the Riccati interior point of
  :mod:`wbto.solvers.ipqp`; its row multipliers are the Lagrange multipliers of the iteration.
- **The price** ``nu`` of the slacks follows the steering rule of Byrd, Nocedal and Waltz
  ("Steering exact penalty methods", 2008): when the QP leaves slacks, the pure feasibility QP
  (cost removed) says how much violation a step could remove; ``nu`` rises until the step
  removes at least ``steering`` of it, and it stays above ``nu_margin`` times the largest
  multiplier.
- **The step** is a nonlinear rollout along the QP's step with its feedback gains, accepted by
  backtracking on the exact l1 merit ``cost + nu * sum |violation|`` (gaps closed as in FDDP).
- **Restoration.** When the linearised rows cannot be met at all (the l1 feasibility QP
  leaves slacks), the iterations minimise the violation of the rows alone, until the
  linearised rows can be met again (then back to the cost) or until the violation is
  stationary on a gap-free point. ``restoration: l1`` (default): the l1 violation ``sum
  |excess|`` by the l1 feasibility QP with a proximal trust region (Fletcher's Sl1QP);
  stationary when the QP's row multipliers ``y`` are valid l1 multipliers (``|y| <= 1``,
  ``y = sign(excess)`` on the violated rows, 0 on the rows strictly inside) and cancel the
  gradient of the violated rows: ``|P grad(y'g)|^2 <= stationarity * |P grad(e'g)|^2`` (a
  first-order certificate, invariant to scaling the rows or the controls). ``squared``:
  ``V = 0.5 sum excess^2`` by Gauss-Newton steps (slacks priced ``0.5 s^2``); stationary when
  ``|P grad_u V|^2 <= stationarity * V``. Gradients are exact, by the adjoint recursion through
  the dynamics, projected on the torque box. A stationary violation above
  ``violation_tolerance`` is the certificate of status ``infeasible``; the measure, the
  gradients and the rows and knots that carry the violation are in
  ``diagnostics["certificate"]``. Measured (docs/solver.md): l1 certified robot jumps in
  26-44 iterations where squared was still far from stationary after 100.
- **Gaps.** From a start with gaps the QP's full step is taken first (``close_gaps_first``,
  as FDDP closes them), whatever it does to the merit.
- **Stopping**: primal (largest gap and row violation), dual (``max |dL/du_k|`` of the whole
  Lagrangian with the costates of the dynamics) and complementarity (``max |z_i| * distance to
  its bound``), each below its tolerance: status ``converged``. Every status says which
  evidence it rests on (``diagnostics["verdict"]``): ``feasible`` at a KKT point or on a
  dynamically exact trajectory that meets every row, ``infeasible`` with the certificate,
  ``undecided`` otherwise.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np

from .fddp import SolverResult
from .ipqp import IPSettings, LQKnot, solve_lq_qp
from .problem import ShootingProblem, changeable_rows, row_violation

SQP_STOP_CRITERION = (
    "KKT of the whole problem: max gap and max row violation < violation_tolerance, "
    "max |dL/du| (costates of the dynamics, row and box multipliers) < dual_tolerance, "
    "max |z| * distance to the bound < complementarity_tolerance")


@dataclass
class SQPSettings:
    max_iterations: int = 200
    violation_tolerance: float = 1e-6
    dual_tolerance: float = 1e-6
    complementarity_tolerance: float = 1e-6
    nu_initial: float = 10.0
    nu_max: float = 1e8
    nu_margin: float = 2.0
    steering: float = 0.1
    stationarity: float = 1e-6  # |P grad V|^2 <= stationarity * V: V stationary (infeasible)
    # the l1 certificate's active set: a row within active_tolerance * (largest violation) of
    # a bound, inside or outside, counts as at that bound (its bound moved to the row's value);
    # the violation left on the other rows minus the bounds' tightening must stay positive
    active_tolerance: float = 1e-3
    reg_initial: float = 1e-8
    reg_max: float = 1e6
    armijo: float = 1e-4
    min_step: float = 1e-4
    restoration_prox: float = 1e-6  # proximal weight of the feasibility QP (its Hessian)
    # the trust region of restoration: its proximal weight (added to restoration_prox) times
    # restoration_prox_increase, at least restoration_prox_floor, after a step cut below 0.5;
    # divided by restoration_prox_decrease after a full step; kept otherwise
    restoration_prox_increase: float = 10.0
    restoration_prox_decrease: float = 10.0
    restoration_prox_floor: float = 1e-3
    # restoration (l1): a full step that the merit rejects is corrected once from the rows'
    # values at it (second-order correction, WholeHorizonSQP._soc_knots) before backtracking
    second_order_correction: bool = False
    # the violation measure that restoration minimises: squared (V = 0.5 sum excess^2,
    # Gauss-Newton steps) or l1 (sum |excess|, the l1 feasibility QP with a proximal trust
    # region; stationary when the QP's multipliers cancel its gradient)
    restoration: str = "l1"
    # restoration also after `short_steps` iterations in a row whose step stayed below
    # `short_step` with rows still violated (the linearised rows can be met, but the
    # nonlinear rows do not follow the QP's step: a far jump crept at steps of 0.03-0.06,
    # docs/solver.md). A restoration returns to the cost once the rows are met, or once the
    # linearised rows can be met and the violation fell to `restoration_progress` of its value
    # at the entry; 0 (default): only once the rows are met (with 0.5 a forward jump went back
    # to the cost at half its violation, crept there at nu = 1e5 and re-entered restoration,
    # undecided after 60 iterations; with 0 certified in 16: docs/solver.md)
    short_step: float = 0.1
    short_steps: int = 3
    # restoration also when the rows' violation (l1, with the gaps) has not fallen below
    # stagnation_ratio of its value stagnation_iterations iterations back (a vertical jump
    # took steps of 0.25-0.5 at nu = 1e3 for 20 iterations at a violation of 5.2e-3:
    # docs/solver.md)
    stagnation_iterations: int = 5
    stagnation_ratio: float = 0.9
    restoration_progress: float = 0.0
    # a start with gaps: take the QP's full step first (a velocity-limited jump at 0.8 of
    # the limits, docs/solver.md: feasible after 8 iterations instead of none in 150)
    close_gaps_first: bool = True
    # ... unless the full step's rollout diverges: the gap-closing step is then the largest of
    # 1, 1/2, 1/4, ... whose l1 violation (rows and gaps) stays below gap_close_growth x the
    # start's (a cold forward jump's full step reached 1e29-1e31: docs/solver.md); none down to
    # min_step: the merit line search
    gap_close_growth: float = 1e3
    # stop (status cost_stalled, verdict feasible by the trajectory, not a KKT point) when the
    # iterates have met every row without gaps for cost_stall_iterations iterations in a row
    # and their cost moved by at most cost_stall_tolerance x max(1, |cost|): a 1 cm vertical jump
    # held its cost to 10 digits from iteration 5 while its dual residual oscillated at
    # 1e-2..1e-1 up to the 100-iteration budget (357 s; docs/solver.md). 0: never
    # ... and while the dual residual has not fallen below cost_stall_dual_ratio of its value
    # at the window's start (a velocity-limited jump converging linearly holds its cost too)
    cost_stall_iterations: int = 10
    cost_stall_tolerance: float = 1e-9
    cost_stall_dual_ratio: float = 0.1
    # stop (status restoration_stalled, verdict undecided) when restoration has lowered its l1
    # violation (rows and gaps) by less than a factor restoration_stall_ratio over
    # restoration_stall_iterations iterations without reaching its certificate: a 0.30 m jump
    # from a continuation start crept from 0.644 to 0.640 over 80 iterations (the proximal
    # weight alternating 1e-3 / 1e-4, steps of 1 and 1/64), undecided at the budget after 10
    # minutes; stopping frees the time for a second start (docs/solver.md). 40: the
    # short velocity-limited jump at 0.1 of its limits crept 0.9 % in 20 iterations, 2.2 % in
    # 44, then reached its certificate at iteration 61. 0: never
    restoration_stall_iterations: int = 40
    restoration_stall_ratio: float = 0.99
    # stop (status feasible_found, verdict feasible by the trajectory, not optimal) at the first
    # iterate that is gap-free and within every row: where the question is only whether the rows
    # can be met (the limit study's points, wbto.pipeline.solve.for_description); a start within
    # every row stops at once
    stop_when_feasible: bool = False
    qp: IPSettings = field(default_factory=IPSettings)
    verbose: bool = False
    # the whole-horizon QP: native (src/native/ipqp.cpp) or python (wbto.solvers.ipqp)
    backend: str = "native"

    @classmethod
    def from_config(cls, cfg: dict) -> "SQPSettings":
        """From a mode-constrained solver config (configs/solvers/constrained.yaml): the
        top-level ``max_iterations``, ``violation_tolerance``, ``verbose``, ``backend`` (the
        compiled QP or the NumPy one, as for the knots), the block ``sqp``
        (its keys are the fields here; ``qp`` those of :class:`IPSettings`)."""
        block = dict(cfg.get("sqp") or {})
        qp = IPSettings(**block.pop("qp", {}))
        names = {f for f in cls.__dataclass_fields__ if f not in ("qp", "verbose")}
        unknown = sorted(set(block) - names)
        if unknown:
            raise ValueError(f"sqp: unknown keys {unknown} (allowed: {sorted(names)})")
        out = cls(qp=qp, **block)
        out.max_iterations = int(cfg.get("max_iterations", out.max_iterations))
        out.violation_tolerance = float(cfg.get("violation_tolerance", out.violation_tolerance))
        out.verbose = bool(cfg.get("verbose", out.verbose))
        out.backend = str(cfg.get("backend", out.backend))
        return out


class _Point:
    """A trajectory with every knot evaluated (calc and calc_diff)."""

    def __init__(self, problem: ShootingProblem, xs, us, masks):
        self.xs = [np.asarray(x, float) for x in xs]
        self.us = [np.asarray(u, float) for u in us]
        st = problem.state
        self.datas = [m.create_data() for m in problem.stages]
        self.tdata = problem.terminal.create_data()
        self.cost = 0.0
        self.gaps = []
        self.viol = []
        for k, (m, d) in enumerate(zip(problem.stages, self.datas)):
            m.calc(d, self.xs[k], self.us[k])
            self.cost += float(d.cost)
            self.gaps.append(st.difference(self.xs[k + 1], d.xnext))
            v = row_violation(d.g, m.g_lower, m.g_upper) if m.nc else np.zeros(0)
            self.viol.append(np.where(masks[k], v, 0.0) if m.nc else v)
        term = problem.terminal
        term.calc(self.tdata, self.xs[-1])
        self.cost += float(self.tdata.cost)
        self.viol.append(row_violation(self.tdata.g, term.g_lower, term.g_upper)
                         if term.nc else np.zeros(0))
        self.violation_l1 = float(sum(np.sum(v) for v in self.viol))
        self.violation_sq = 0.5 * float(sum(np.sum(v * v) for v in self.viol))
        self.gap_sq = 0.5 * float(sum(np.sum(g * g) for g in self.gaps))
        self.max_violation = max([0.0] + [float(np.max(v)) for v in self.viol if v.size])
        self.max_gap = max([0.0] + [float(np.max(np.abs(g))) for g in self.gaps])
        self.gap_l1 = float(sum(np.sum(np.abs(g)) for g in self.gaps))
        self.problem = problem
        self.diffed = False

    def diff(self):
        if not self.diffed:
            for k, (m, d) in enumerate(zip(self.problem.stages, self.datas)):
                m.calc_diff(d, self.xs[k], self.us[k])
            self.problem.terminal.calc_diff(self.tdata, self.xs[-1])
            self.diffed = True


class WholeHorizonSQP:
    """Solver of a :class:`ShootingProblem` with rows at any knot and a torque box."""

    def __init__(self, problem: ShootingProblem, settings: SQPSettings | None = None):
        self.problem = problem
        self.settings = settings or SQPSettings()
        self.masks = None
        if self.settings.backend == "native":
            from .native_ipqp import solve_lq_qp_native
            self._solve_qp = solve_lq_qp_native
        elif self.settings.backend == "python":
            self._solve_qp = solve_lq_qp
        else:
            raise ValueError(f"backend: {self.settings.backend!r}; allowed: native, python")

    # ----- the QP of a point -------------------------------------------------------------------
    def _qp_knots(self, pt: _Point, nu: float, reg: float, feasibility: bool,
                  squared: bool = False) -> list:
        """LQ knots of the QP at ``pt``; ``feasibility``: the cost replaced by a proximal term
        and the rows priced 1 (l1), or with ``squared`` by 0.5 s^2 (the squared violation)."""
        prob, N = self.problem, self.problem.horizon
        knots = []
        models = list(prob.stages) + [prob.terminal]
        datas = pt.datas + [pt.tdata]
        for k, (m, d) in enumerate(zip(models, datas)):
            nu_k = 0 if k == N else m.nu
            ndx = prob.state.ndx
            if feasibility:
                rho = self.settings.restoration_prox + reg
                Q, q = rho * np.eye(ndx), np.zeros(ndx)
                R, S, r = rho * np.eye(nu_k), np.zeros((ndx, nu_k)), np.zeros(nu_k)
            else:
                Q, q = d.Lxx + reg * np.eye(ndx), d.Lx
                if k < N:
                    R, S, r = d.Luu + reg * np.eye(nu_k), d.Lxu, d.Lu
                else:
                    R, S, r = np.zeros((0, 0)), np.zeros((ndx, 0)), np.zeros(0)
            if m.nc:
                mask = self._mask(k, m)
                lo = np.where(mask, m.g_lower - d.g, -np.inf)
                hi = np.where(mask, m.g_upper - d.g, np.inf)
                Gx, Gu = d.Gx, (d.Gu if k < N else np.zeros((m.nc, 0)))
            else:
                lo = hi = np.zeros(0)
                Gx, Gu = np.zeros((0, ndx)), np.zeros((0, nu_k))
            price = np.full(lo.shape, (0.0 if squared else 1.0) if feasibility else nu)
            price2 = np.ones(lo.shape) if squared else None
            if k < N:
                du_lo = np.asarray(m.u_lower, float) - pt.us[k]
                du_hi = np.asarray(m.u_upper, float) - pt.us[k]
                knots.append(LQKnot(Q=Q, q=q, R=R, S=S, r=r, A=d.Fx, B=d.Fu, c=pt.gaps[k],
                                    G_x=Gx, G_u=Gu, lo=lo, hi=hi, price=price,
                                    du_lo=du_lo, du_hi=du_hi, price2=price2))
            else:
                knots.append(LQKnot(Q=Q, q=q, R=R, S=S, r=r, A=None, B=None, c=None,
                                    G_x=Gx, G_u=Gu, lo=lo, hi=hi, price=price,
                                    du_lo=np.zeros(0), du_hi=np.zeros(0), price2=price2))
        return knots

    def _soc_knots(self, pt: _Point, qp, trial: _Point, prox: float) -> list:
        """The restoration QP at ``pt`` with its rows' bounds moved by the model's error at the
        rejected full step ``trial`` (second-order correction, as in Fletcher's Sl1QP): the
        rows of the step ``d'`` are ``g(trial) + G (d' - d)`` instead of ``g(pt) + G d'``, so
        that the step corrects what the linearisation missed along ``d`` (the QP's ``dx``,
        ``du``)."""
        prob, N = self.problem, self.problem.horizon
        knots = self._qp_knots(pt, 1.0, prox, True)
        datas, tdatas = pt.datas + [pt.tdata], trial.datas + [trial.tdata]
        models = list(prob.stages) + [prob.terminal]
        for k, (m, kn) in enumerate(zip(models, knots)):
            if not m.nc:
                continue
            d, t = datas[k], tdatas[k]
            model = d.g + d.Gx @ qp.dx[k] + (d.Gu @ qp.du[k] if k < N else 0.0)
            shift = t.g - model
            kn.lo = kn.lo - shift
            kn.hi = kn.hi - shift
        return knots

    # ----- the KKT residual of the whole problem ------------------------------------------------
    def kkt(self, pt: _Point, z_row, z_box) -> dict:
        """(primal, dual, complementarity) at ``pt`` with row multipliers ``z_row`` (signed,
        per knot) and box multipliers ``z_box``."""
        pt.diff()
        s = self.settings
        prob, N = self.problem, self.problem.horizon
        models = list(prob.stages) + [prob.terminal]
        datas = pt.datas + [pt.tdata]
        lam = None
        dual = 0.0
        comp = 0.0
        terms = 0.0  # the largest entry of the terms that cancel in dL/du
        for k in range(N, -1, -1):
            m, d = models[k], datas[k]
            gx = d.Lx.copy()
            if m.nc:
                gx = gx - d.Gx.T @ z_row[k]
            if k < N:
                gu = d.Lu.copy()
                parts = [d.Lu, z_box[k], d.Fu.T @ lam]
                if m.nc:
                    parts.append(d.Gu.T @ z_row[k])
                    gu = gu - parts[-1]
                gu = gu - z_box[k] + parts[2]
                gx = gx + d.Fx.T @ lam
                if m.nu:
                    dual = max(dual, float(np.max(np.abs(gu))))
                    terms = max([terms] + [float(np.max(np.abs(v))) for v in parts])
                    lo, hi = np.asarray(m.u_lower), np.asarray(m.u_upper)
                    dist = np.where(z_box[k] > 0, pt.us[k] - lo, hi - pt.us[k])
                    dist = np.where(np.isfinite(dist), dist, 0.0)
                    comp = max(comp, float(np.max(np.abs(z_box[k]) * np.abs(dist), initial=0)))
            if m.nc:
                mask = self._mask(k, m)
                dist = np.where(z_row[k] > 0, d.g - m.g_lower, m.g_upper - d.g)
                dist = np.where(np.isfinite(dist) & mask, dist, 0.0)
                comp = max(comp, float(np.max(np.abs(z_row[k]) * np.abs(dist), initial=0)))
            lam = gx
        primal = max(pt.max_gap, pt.max_violation)
        # IPOPT's scaling of the dual and complementarity residuals: by the mean multiplier
        # when it exceeds 100
        zs = [np.abs(z) for z in list(z_row) + list(z_box) if np.size(z)]
        count = sum(z.size for z in zs)
        zmean = float(sum(np.sum(z) for z in zs) / count) if count else 0.0
        scale = max(100.0, zmean) / 100.0
        # the dual residual relative to the terms that cancel in it (the cost gradient, the
        # costates through the dynamics, the row and box multipliers) when they exceed 1, as
        # SNOPT scales its optimality test by the multipliers (on the catalogue's forward
        # jump near its optimum they are below 1: measured, the test there is absolute)
        dual_scale = max(1.0, terms)
        return dict(primal=primal, dual=dual, complementarity=comp, multiplier_scale=scale,
                    dual_scale=dual_scale,
                    converged=bool(primal <= s.violation_tolerance
                                   and dual <= s.dual_tolerance * max(scale, dual_scale)
                                   and comp <= s.complementarity_tolerance * scale))

    # ----- the step -----------------------------------------------------------------------------
    def _trial(self, pt: _Point, qp, alpha: float) -> _Point:
        prob, st = self.problem, self.problem.state
        xs = [prob.x0.copy()]
        us = []
        for k, m in enumerate(prob.stages):
            x_lin = st.integrate(pt.xs[k], alpha * qp.dx[k])
            u = pt.us[k] + alpha * qp.du[k] + qp.K[k] @ st.difference(x_lin, xs[k])
            u = np.clip(u, m.u_lower, m.u_upper)
            us.append(u)
            d = m.create_data()
            m.calc(d, xs[k], u)
            xnext = d.xnext
            if alpha < 1.0 and np.any(pt.gaps[k]):  # keep (1 - alpha) of the gap, as FDDP
                xnext = st.integrate(xnext, -(1.0 - alpha) * pt.gaps[k])
            xs.append(xnext)
        return _Point(prob, xs, us, self.masks)

    def _merit(self, pt: _Point, nu: float, restoration: bool) -> float:
        if restoration and self.settings.restoration == "l1":
            return pt.violation_l1 + pt.gap_l1
        if restoration:  # the squared violation V
            return pt.violation_sq + pt.gap_sq
        return pt.cost + nu * (pt.violation_l1 + pt.gap_l1)

    def _mask(self, k: int, m) -> np.ndarray:
        """The rows of knot ``k`` that the controls can change (every terminal row)."""
        return self.masks[k] if k < self.problem.horizon else np.ones(m.nc, bool)

    def _excess(self, pt: _Point) -> list:
        """Per knot (running, then terminal) the signed excess ``g - clip(g, lower, upper)``
        of the changeable rows (0 elsewhere)."""
        prob = self.problem
        models = list(prob.stages) + [prob.terminal]
        datas = pt.datas + [pt.tdata]
        out = []
        for k, (m, d) in enumerate(zip(models, datas)):
            if not m.nc:
                out.append(np.zeros(0))
                continue
            mask = self._mask(k, m)
            out.append(np.where(mask, d.g - np.clip(d.g, m.g_lower, m.g_upper), 0.0))
        return out

    def _l1_multipliers(self, pt: _Point, qp, e) -> tuple:
        """(valid, |P grad(y'g)|^2, moved) with ``y = -z_row`` of the l1 feasibility QP, the
        multipliers of the l1 violation.

        Rows within ``eps = active_tolerance * max violation`` of a bound, inside or outside,
        count as at that bound: the certificate is that of the problem with those bounds moved
        to the rows' values (outside: relaxed, inside: tightened by less than ``eps``). Valid
        when |y| <= 1 (within 1e-6), every row violated by more than ``eps`` carries y =
        sign(excess) (within 1e-3), a row at its lower bound y <= 0 and at its upper y >= 0,
        and the other rows none (within 1e-3 of the price; the interior point leaves inactive
        ones about 1e-8). ``moved``: ``(l1 violation of the rows beyond eps, total
        tightening, rows moved)``; the moved problem's violation is a lower bound of this one's
        up to the tightening: ``phi(x) >= phi_moved(x) - tightening`` for every ``x``."""
        prob = self.problem
        models = list(prob.stages) + [prob.terminal]
        datas = pt.datas + [pt.tdata]
        eps = self.settings.active_tolerance * max(pt.max_violation,
                                                   self.settings.violation_tolerance)
        ys, valid = [], True
        beyond = tightening = 0.0
        moved = 0
        for k, (m, d) in enumerate(zip(models, datas)):
            y = -np.asarray(qp.z_row[k], float) if m.nc else np.zeros(0)
            if m.nc:
                mask = self._mask(k, m)
                major = (np.abs(e[k]) > eps) & mask
                valid &= bool(np.all(np.abs(y) <= 1.0 + 1e-6))
                valid &= bool(np.all(np.abs(y[major] - np.sign(e[k][major])) <= 1e-3))
                near_lo = (d.g - m.g_lower <= eps) & ~major & mask
                near_hi = (m.g_upper - d.g <= eps) & ~major & mask
                valid &= bool(np.all(np.abs(y[~near_lo & ~near_hi & ~major & mask]) <= 1e-3))
                # a row at one bound only (not an equality): the sign of that bound's
                # subgradient (y in [-1, 0] at the lower, [0, 1] at the upper)
                valid &= bool(np.all(y[near_lo & ~near_hi] <= 1e-3))
                valid &= bool(np.all(y[near_hi & ~near_lo] >= -1e-3))
                beyond += float(np.sum(np.abs(e[k][major])))
                near = near_lo | near_hi
                dist = np.minimum(d.g - m.g_lower, m.g_upper - d.g)
                relaxed = near & (e[k] != 0)  # outside its bound by less than eps
                # inside its bound by less than eps and carrying a multiplier: bound tightened
                tightened = near & (np.abs(y) > 1e-3) & (dist > 0)
                tightening += float(np.sum(dist[tightened]))
                moved += int(np.count_nonzero(relaxed | tightened))
            ys.append(y)
        return valid, self.weighted_gradient(pt, ys), (beyond, tightening, moved)

    def weighted_gradient(self, pt: _Point, weights) -> float:
        """``|P grad_u (sum_k w_k' g_k)|^2``: the squared norm of the gradient in the controls
        through the dynamics (adjoint recursion) of the rows weighted by ``weights`` (per
        knot), projected on the torque box as in :meth:`violation_gradient`."""
        prob, N = self.problem, self.problem.horizon
        models = list(prob.stages) + [prob.terminal]
        datas = pt.datas + [pt.tdata]
        pt.diff()
        lam, total = None, 0.0
        for k in range(N, -1, -1):
            m, d = models[k], datas[k]
            w = np.asarray(weights[k], float) if m.nc else np.zeros(0)
            gx = d.Gx.T @ w if m.nc else np.zeros(prob.state.ndx)
            if k < N:
                gu = d.Fu.T @ lam + (d.Gu.T @ w if m.nc else 0.0)
                gx = gx + d.Fx.T @ lam
                if m.nu:
                    total += float(np.sum(self._project(pt.us[k], m, gu) ** 2))
            lam = gx
        return total

    @staticmethod
    def _project(u, m, gu):
        """``gu`` without the components that push a control at its bound outwards."""
        lo, hi = np.asarray(m.u_lower, float), np.asarray(m.u_upper, float)
        width = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        tol = 1e-6 * np.maximum(1.0, width)
        out = ((u <= lo + tol) & (gu > 0)) | ((u >= hi - tol) & (gu < 0))
        return np.where(out, 0.0, gu)

    def violation_gradient(self, pt: _Point) -> tuple:
        """``(V, |P grad_u V|^2)``: the squared violation ``V = 0.5 sum excess^2`` of the rows
        and the squared norm of its gradient in the controls through the dynamics (adjoint
        recursion), projected on the torque box (a control at a bound, within 1e-6 of the box's
        width: the interior point leaves an active control about 1e-8 from it, keeps the
        component that points outwards). Exact at ``pt``, no multiplier estimate."""
        return pt.violation_sq, self.weighted_gradient(pt, self._excess(pt))

    def _meets_rows(self, pt: _Point) -> bool:
        """``pt`` is gap-free and within every row (to ``violation_tolerance``)."""
        tol = self.settings.violation_tolerance
        return pt.max_gap <= tol and pt.max_violation <= tol

    def _log(self, line: str) -> None:
        if self.settings.verbose:
            print(line, file=sys.stderr, flush=True)

    # ----- the solve ----------------------------------------------------------------------------
    def solve(self, xs0, us0) -> SolverResult:
        s = self.settings
        t_start = time.perf_counter()
        prob, N = self.problem, self.problem.horizon
        self.masks = changeable_rows(prob, xs0[0], us0[0])
        pt = _Point(prob, xs0, us0, self.masks)
        nu, reg = s.nu_initial, s.reg_initial
        prox = 0.0  # added to restoration_prox in the restoration QP
        qp_failures = 0
        restoration = False
        entry = None  # the violation at a restoration entered after short steps
        short = 0  # iterations in a row with a short step and rows violated
        recent = []  # the violations of the last iterations on the cost (stagnation)
        history = []
        best = None  # (point, gains, iteration) of the lowest-cost gap-free point in the rows
        status, verdict, certificate = "max_iterations", {}, None
        z_row = [np.zeros(m.nc) for m in list(prob.stages) + [prob.terminal]]
        z_box = [np.zeros(m.nu) for m in prob.stages]
        K = [np.zeros((m.nu, prob.state.ndx)) for m in prob.stages]
        timings = dict(qp=0.0, line_search=0.0)
        kkt = {}
        it = 0
        qp_iterations = 0
        stall = []  # the costs of the last iterates in a row that met every row
        crept = []  # the l1 violations (rows and gaps) of the iterations of this restoration
        for it in range(s.max_iterations + 1):
            pt.diff()
            t0 = time.perf_counter()
            v0 = pt.violation_l1 + pt.gap_l1
            if s.stop_when_feasible and self._meets_rows(pt):
                status = "feasible_found"
                kkt = dict(kkt, primal=max(pt.max_gap, pt.max_violation))
                break
            if s.cost_stall_iterations and not restoration and self._meets_rows(pt):
                # (cost, the dual residual of the iteration before)
                stall = (stall + [(pt.cost, kkt.get("dual", np.inf))])[
                    -(s.cost_stall_iterations + 1):]
                costs = [c for c, _ in stall]
                if len(stall) > s.cost_stall_iterations and max(costs) - min(costs) <= \
                        s.cost_stall_tolerance * max(1.0, abs(pt.cost)) and \
                        stall[-1][1] > s.cost_stall_dual_ratio * stall[1][1]:
                    status = "cost_stalled"
                    kkt = dict(kkt, primal=max(pt.max_gap, pt.max_violation),
                               cost_change=float(max(costs) - min(costs)))
                    break
            else:
                stall = []
            feas = None
            if restoration and self._meets_rows(pt):
                restoration, entry = False, None
            elif restoration and pt.max_gap <= s.violation_tolerance and \
                    (entry is None or v0 <= s.restoration_progress * entry):
                # back to the cost as soon as the linearised rows can all be met again
                feas = self._solve_qp(self._qp_knots(pt, 1.0, 0.0, True), s.qp)
                qp_iterations += feas.iterations
                if feas.status != "failed" and feas.slack_sum <= s.violation_tolerance:
                    restoration, entry = False, None  # feas: the steering's feasibility QP
            if not restoration:
                # the QP with the price nu; the feasibility QP only when it leaves slacks
                while True:
                    qp = self._solve_qp(self._qp_knots(pt, nu, reg, False), s.qp)
                    qp_iterations += qp.iterations
                    zmax = max([0.0] + [float(np.max(np.abs(z))) for z in qp.z_row if z.size])
                    if qp.slack_sum > s.violation_tolerance and feas is None:
                        feas = self._solve_qp(self._qp_knots(pt, 1.0, 0.0, True), s.qp)
                        qp_iterations += feas.iterations
                        if feas.slack_sum > s.violation_tolerance:
                            # the linearised rows cannot all be met
                            restoration, entry, recent = True, v0, []
                            break
                    reducible = v0 - (feas.slack_sum if feas is not None else 0.0)
                    steered = (qp.slack_sum <= s.violation_tolerance
                               or v0 - qp.slack_sum >= s.steering * reducible)
                    # the exact-penalty condition nu > |z| only where the duals are true
                    # multipliers: with slacks left they sit at the price itself
                    exact = qp.slack_sum > s.violation_tolerance or nu >= s.nu_margin * zmax
                    if (steered and exact) or nu >= s.nu_max:
                        break
                    nu = min(s.nu_max, max(10.0 * nu, s.nu_margin * zmax) if steered
                             else 10.0 * nu)
                if not restoration and qp.status != "failed":
                    kkt = self.kkt(pt, qp.z_row, qp.z_box)
                    if kkt["converged"]:
                        status = "converged"
                        z_row, z_box, K = qp.z_row, qp.z_box, qp.K
                        break
            if restoration and s.restoration == "l1":
                # the l1 feasibility QP with a proximal trust region (Fletcher's Sl1QP
                # restoration); stationary when its row multipliers y (|y| <= 1) cancel the
                # gradient of the violated rows: |P grad(y'g)|^2 <= stationarity |P grad(e'g)|^2
                qp = self._solve_qp(self._qp_knots(pt, 1.0, prox, True), s.qp)
                qp_iterations += qp.iterations
                e = self._excess(pt)
                grad_e = self.weighted_gradient(pt, [np.sign(v) for v in e])
                valid, grad_y, (beyond, tightening, moved) = self._l1_multipliers(pt, qp, e)
                valid &= beyond - tightening > s.violation_tolerance
                kkt = dict(primal=max(pt.max_gap, pt.max_violation),
                           violation_sq=pt.violation_sq, violation_l1=pt.violation_l1,
                           gradient_sq=grad_y, violated_gradient_sq=grad_e,
                           multipliers_valid=valid, dual=float(np.sqrt(grad_y)),
                           violation_beyond_active=beyond, tightening=tightening,
                           rows_moved=moved,
                           # the violation its QP's step would remove (its model, with the
                           # trust region): evidence beside the multipliers' test
                           predicted_decrease=float(v0 - qp.elastic),
                           restoration_prox=float(s.restoration_prox + prox),
                           complementarity=0.0)
                if pt.max_gap <= s.violation_tolerance and valid and \
                        grad_y <= s.stationarity * grad_e and \
                        pt.max_violation > s.violation_tolerance:
                    status = "infeasible"
                    certificate = self._certificate(pt, qp, kkt)
                    break
            elif restoration:
                # the squared violation's Gauss-Newton step (as wbto.solvers.feasibility, here
                # over the whole horizon): rows priced 0.5 s^2, a proximal trust region
                qp = self._solve_qp(self._qp_knots(pt, 1.0, prox, True, squared=True), s.qp)
                qp_iterations += qp.iterations
                V, grad_sq = self.violation_gradient(pt)
                kkt = dict(primal=max(pt.max_gap, pt.max_violation), violation_sq=V,
                           gradient_sq=grad_sq, dual=float(np.sqrt(grad_sq)),
                           complementarity=0.0)
                # only a point without gaps can be stationary (with gaps the step's model
                # closes them, which may cost row violation); stationary: the projected
                # gradient of V is small against V (|P grad V|^2 <= stationarity * V)
                if pt.max_gap <= s.violation_tolerance and \
                        grad_sq <= s.stationarity * V and \
                        pt.max_violation > s.violation_tolerance:
                    status = "infeasible"
                    certificate = self._certificate(pt, qp, kkt)
                    break
            if restoration and s.restoration_stall_iterations:
                crept.append(v0)
                w = s.restoration_stall_iterations
                if len(crept) > w and v0 > s.restoration_stall_ratio * crept[-w - 1]:
                    status = "restoration_stalled"
                    kkt = dict(kkt, restoration_violation=[float(crept[-w - 1]), float(v0)])
                    break
            elif not restoration:
                crept = []
            timings["qp"] += time.perf_counter() - t0
            if qp.status == "failed":  # no Riccati factorisation: regularise and retry
                qp_failures += 1
                reg *= 100.0
                if reg > s.reg_max:
                    status = "numerical_failure"
                    break
                continue
            if it == s.max_iterations:
                break
            # line search on the merit
            t0 = time.perf_counter()
            price = 1.0 if restoration else nu
            m0 = self._merit(pt, price, restoration)
            # the QP's model of the merit falls by pred (its gaps closed, its slacks left)
            if restoration and s.restoration == "l1":
                pred = v0 - qp.elastic
            elif restoration:
                pred = pt.violation_sq + pt.gap_sq - qp.elastic
            else:
                pred = nu * v0 - qp.objective
            alpha, accepted = 1.0, None
            noise = 10.0 * np.finfo(float).eps * max(1.0, abs(m0)) * (N + 1)
            if pt.max_gap > s.violation_tolerance and (restoration or s.close_gaps_first):
                # first close the gaps: the full step of the QP (as FDDP's first full step),
                # whatever it does to the merit, as long as its rollout does not diverge
                bound = s.gap_close_growth * max(1.0, v0)
                while accepted is None and alpha >= s.min_step:
                    trial = self._trial(pt, qp, alpha)
                    v1 = trial.violation_l1 + trial.gap_l1
                    if np.isfinite(v1) and np.isfinite(trial.cost) and v1 <= bound:
                        accepted = trial
                        break
                    alpha *= 0.5
                if accepted is None:
                    alpha = 1.0  # every gap-closing step diverged: the merit decides
                elif alpha < 1.0:
                    self._log(f"     gap-closing step cut to {alpha:.3g}: the full step's "
                              "rollout diverged")
            while accepted is None and alpha >= s.min_step:
                trial = self._trial(pt, qp, alpha)
                m1 = self._merit(trial, price, restoration)
                if m1 <= m0 - s.armijo * alpha * max(pred, 0) or \
                        (pred <= noise and m1 <= m0 + noise):  # at rounding level
                    accepted = trial
                    break
                if alpha == 1.0 and restoration and s.restoration == "l1" and \
                        s.second_order_correction and pt.max_gap <= s.violation_tolerance \
                        and np.isfinite(m1):  # a diverged rollout's rows correct nothing
                    soc = self._solve_qp(self._soc_knots(pt, qp, trial, prox), s.qp)
                    qp_iterations += soc.iterations
                    if soc.status != "failed":
                        trial2 = self._trial(pt, soc, 1.0)
                        m2 = self._merit(trial2, price, restoration)
                        self._log(f"     second-order correction: merit {m1:.4e} -> {m2:.4e}")
                        if m2 <= m0 - s.armijo * max(pred, 0):
                            accepted, qp = trial2, soc
                            break
                alpha *= 0.5
            timings["line_search"] += time.perf_counter() - t0
            history.append(dict(iteration=it, cost=pt.cost, violation=pt.max_violation,
                                gap=pt.max_gap, nu=nu, alpha=alpha if accepted else 0.0,
                                restoration=restoration, qp_iterations=qp.iterations,
                                predicted=float(pred), merit=float(m0), **kkt))
            self._log(f"{it:4d} cost {pt.cost:.6e} viol {pt.max_violation:.2e} gap "
                      f"{pt.max_gap:.2e} dual {kkt['dual']:.2e} comp "
                      f"{kkt['complementarity']:.2e} nu {nu:.1e} alpha "
                      f"{alpha if accepted else 0:.3g} merit {m0:.3e} pred {pred:.2e} "
                      f"prox {prox:.0e} qp {qp.iterations}{' R' if restoration else ''}")
            z_row, z_box, K = qp.z_row, qp.z_box, qp.K
            if self._meets_rows(pt) and (best is None or pt.cost < best[0].cost):
                best = (pt, K, it)  # the lowest-cost point within every row so far
            if accepted is None:
                reg *= 100.0
                if reg > s.reg_max:
                    status = "diverged"
                    break
                continue
            reg = max(s.reg_initial, reg / 10.0)
            if not restoration:
                short = short + 1 if (alpha < s.short_step
                                      and pt.max_violation > s.violation_tolerance) else 0
                # stagnation: rows still violated and their violation not reduced to
                # stagnation_ratio of its value stagnation_iterations iterations back
                v1 = accepted.violation_l1 + accepted.gap_l1
                recent = (recent + [v0])[-s.stagnation_iterations:]
                stagnant = (accepted.max_violation > s.violation_tolerance
                            and len(recent) == s.stagnation_iterations
                            and v1 > s.stagnation_ratio * recent[0])
                if short >= s.short_steps or stagnant:
                    restoration, entry, short, prox, recent = True, v0, 0, 0.0, []
            if restoration:  # a trust region on the violation's model (Levenberg-Marquardt)
                prox = max(s.restoration_prox_increase * prox, s.restoration_prox_floor) \
                    if alpha < 0.5 else (max(0.0, prox / s.restoration_prox_decrease)
                                         if alpha == 1.0 else prox)
                prox = min(max(prox, 0.0), 1e6)
            pt = accepted
        if status not in ("converged", "infeasible") and best is not None and \
                not (self._meets_rows(pt) and pt.cost <= best[0].cost):
            # not at a KKT point: the plan returned is the best one within every row met on
            # the way (the iterations may leave the feasible set again on the cost)
            pt, K = best[0], best[1]
            kkt = dict(kkt, primal=max(pt.max_gap, pt.max_violation), returned_iteration=best[2])
        elapsed = time.perf_counter() - t_start
        verdict = self._verdict(status, kkt, certificate)
        result = SolverResult(
            status=status, xs=pt.xs, us=pt.us, K=K, k=[np.zeros(m.nu) for m in prob.stages],
            iterations=it, cost=pt.cost, stop=kkt.get("dual", np.inf), max_gap=pt.max_gap,
            timings=dict(timings, total=elapsed), history=history,
            message=SQP_STOP_CRITERION,
            diagnostics=dict(verdict=verdict, kkt=kkt, nu=nu, qp_iterations=qp_iterations,
                             qp_failures=qp_failures,
                             max_violation=pt.max_violation,
                             **({"certificate": certificate} if certificate else {})))
        # the fields that the pipeline reports for mode constrained (wbto.pipeline.solve)
        result.qp_iterations = qp_iterations
        result.violation_per_kind = self.violation_per_kind(pt)
        result.dual_infeasibility = float(kkt.get("dual", np.inf))
        result.feasibility = dict(verdict=verdict["verdict"], evidence=verdict["evidence"])
        if certificate:
            result.feasibility["minimum_violation"] = dict(
                max_violation=certificate["max_violation"],
                per_kind=result.violation_per_kind,
                violated_knots=sorted({r["knot"] for r in certificate["rows"]}))
        return result

    def violation_per_kind(self, pt: _Point) -> dict:
        """``{kind: largest violation}`` of the rows at ``pt`` (kinds of ``g_kinds``)."""
        prob = self.problem
        out = {}
        for m, v in zip(list(prob.stages) + [prob.terminal], pt.viol):
            kinds = list(m.g_kinds) if m.nc and m.g_kinds else ["row"] * int(m.nc)
            for kind, value in zip(kinds, v):
                out[str(kind)] = max(out.get(str(kind), 0.0), float(value))
        return dict(sorted(out.items()))

    def _certificate(self, pt: _Point, qp, kkt) -> dict:
        """The evidence of ``infeasible`` at a gap-free point with a positive violation: with
        ``restoration: l1`` the l1 violation is stationary (the l1 feasibility QP's multipliers
        ``y``, valid for it, cancel the gradient of the violated rows: ``|P grad(y'g)|^2 <=
        stationarity * |P grad(e'g)|^2``, ``e`` the signs of their excess); with ``squared``
        the squared violation ``V`` is (``|P grad_u V|^2 <= stationarity * V``). The rows and
        knots that carry the violation with their excess and their multiplier in the last
        restoration QP."""
        prob = self.problem
        models = list(prob.stages) + [prob.terminal]
        datas = pt.datas + [pt.tdata]
        rows = []
        for k, (m, d, v, z) in enumerate(zip(models, datas, pt.viol, qp.z_row)):
            for i in np.flatnonzero(v > self.settings.violation_tolerance):
                excess = float(d.g[i] - np.clip(d.g[i], m.g_lower[i], m.g_upper[i]))
                rows.append(dict(knot=k, row=int(i), kind=str(m.g_kinds[i]) if m.g_kinds
                                 else "row", violation=float(v[i]), excess=excess,
                                 qp_multiplier=float(z[i])))
        out = dict(measure=self.settings.restoration, violation_l1=pt.violation_l1,
                   max_violation=pt.max_violation, violation_sq=pt.violation_sq,
                   gradient_sq=kkt["gradient_sq"], rows=rows)
        if self.settings.restoration == "l1":
            out.update(violated_gradient_sq=kkt["violated_gradient_sq"],
                       stationarity=kkt["gradient_sq"] / kkt["violated_gradient_sq"],
                       active_tolerance=self.settings.active_tolerance,
                       violation_beyond_active=kkt["violation_beyond_active"],
                       tightening=kkt["tightening"], rows_moved=kkt["rows_moved"],
                       predicted_decrease=kkt["predicted_decrease"],
                       restoration_prox=kkt.get("restoration_prox"))
        else:
            out.update(stationarity=kkt["gradient_sq"] / kkt["violation_sq"])
        return out

    def _verdict(self, status, kkt, certificate) -> dict:
        s = self.settings
        if status == "converged":
            return dict(verdict="feasible", evidence="KKT point of the whole problem: "
                        f"primal {kkt['primal']:.1e}, dual {kkt['dual']:.1e}, complementarity "
                        f"{kkt['complementarity']:.1e}")
        if status == "infeasible":
            if certificate["measure"] == "l1":
                return dict(verdict="infeasible", evidence=(
                    "stationary point of the l1 violation of the rows, without gaps: max "
                    f"violation {certificate['max_violation']:.3e} > {s.violation_tolerance:.0e}"
                    f", l1 {certificate['violation_l1']:.3e}, multipliers valid, "
                    f"|P grad(y'g)|^2 / |P grad(e'g)|^2 {certificate['stationarity']:.1e} <= "
                    f"{s.stationarity:.0e}; {certificate['rows_moved']} rows within "
                    f"{s.active_tolerance:.0e} x max violation of a bound counted at it: l1 "
                    f"beyond them {certificate['violation_beyond_active']:.3e}, bounds "
                    f"tightened by {certificate['tightening']:.1e} in all"))
            return dict(verdict="infeasible", evidence=(
                "stationary point of the squared violation V of the rows, without gaps: max "
                f"violation {certificate['max_violation']:.3e} > {s.violation_tolerance:.0e}, "
                f"V {certificate['violation_sq']:.3e}, |P grad V|^2 / V "
                f"{certificate['stationarity']:.1e} <= {s.stationarity:.0e}"))
        returned = kkt.get("returned_iteration")
        if kkt.get("primal", np.inf) <= s.violation_tolerance and \
                (status != "numerical_failure" or returned is not None):
            # a dynamically exact trajectory that meets every row proves feasibility, without
            # being optimal
            where = "" if returned is None else (
                f" (the lowest-cost such point, of iteration {returned}; the dual residual is "
                "the last iterate's)")
            if status == "feasible_found":
                where += "; the solve stops at the first such iterate (stop_when_feasible)"
            if status == "cost_stalled":
                where += (f"; its cost changed by {kkt['cost_change']:.1e} over the last "
                          f"{s.cost_stall_iterations} iterations within every row")
            return dict(verdict="feasible", evidence=(
                f"status {status}: a trajectory with every gap and row violation below "
                f"{s.violation_tolerance:.0e} (primal {kkt['primal']:.1e}){where}, not a KKT "
                f"point (dual {kkt.get('dual', np.inf):.1e})"), kkt=kkt)
        if status == "restoration_stalled":
            before, now = kkt["restoration_violation"]
            return dict(verdict="undecided", evidence=(
                f"status restoration_stalled: the restoration lowered the l1 violation only "
                f"from {before:.4g} to {now:.4g} over {s.restoration_stall_iterations} "
                "iterations, without a stationary point (no certificate)"), kkt=kkt)
        return dict(verdict="undecided", evidence=f"status {status}: neither a KKT point nor a "
                    "stationary violation was reached", kkt=kkt)
