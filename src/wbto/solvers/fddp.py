"""Box-constrained feasibility-driven DDP (mode ``penalty``).

The algorithm follows Mastalli et al., "Crocoddyl: An Efficient and Versatile Framework for
Multi-Contact Optimal Control" (ICRA 2020) for the multiple-shooting treatment of the dynamics
gaps, and Tassa, Mansard and Todorov, "Control-Limited Differential Dynamic Programming"
(ICRA 2014) and Mastalli et al., "A Feasibility-Driven Approach to Control-Limited DDP"
(Autonomous Robots 2022) for the control box:

- the gaps ``f_{k+1} = f(x_k, u_k) ⊖ x_{k+1}`` enter the Riccati recursion through
  ``V'_x + V'_xx f``;
- the control step is the solution of a box QP (projected Newton) at each stage; the feedback
  gains act only on the free controls;
- the nonlinear rollout contracts the gaps by ``(1 - alpha)`` and clamps the controls; a full
  step closes every gap, after which the trajectory stays dynamically feasible;
- a step is accepted by the FDDP acceptance test on the expected improvement; the
  regularisation ``mu`` of ``Quu`` and ``Vxx`` grows when a step is small or a factorisation
  fails, and shrinks after a large step.

Stopping criterion (``stop_criterion`` in the results): the trajectory is feasible (every gap
below ``gap_tolerance``) and ``sum_k |P(Qu_k)|^2 < stop_tolerance``, where ``P`` removes the
components of the gradient that push a control against an active bound (the projected gradient
of the box QP at ``du = 0``). At the optimum of the control-limited problem this vanishes.

Faults (:mod:`wbto.solvers.faults`): a NaN or inf in the initial trajectory, the derivatives,
``Qu``/``Quu`` or non-finite settings end the solve with status ``numerical_failure``; a
factorisation that fails (or a non-finite value function) raises the regularisation, and beyond
``reg_max`` the status is ``diverged``; a trial rollout or cost that is not finite is a
rejected step. ``diagnostics`` then names the iteration, the knot and the quantity.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.linalg import LinAlgError

from .box_qp import chol_solve, solve_box_qp
from .faults import (NUMERICAL_FAILURE, NumericalFailure, all_finite, check_finite,
                     check_settings)
from .problem import ShootingProblem

SETTINGS_CHECKED = ("stop_tolerance", "gap_tolerance", "reg_initial", "reg_min", "reg_max",
                    "reg_increase", "reg_decrease", "step_factor", "min_step")

_minimum, _maximum, _sum = np.minimum, np.maximum, np.add.reduce

STOP_CRITERION = ("feasible (all gaps < gap_tolerance) and sum_k |projected Qu_k|^2 < "
                  "stop_tolerance")


def iteration_line(entry: dict) -> str:
    """The verbose line of one iteration (the CLI's progress bar reads its ``[fddp] iter N``)."""
    return (f"[fddp] iter {entry['iteration']:4d} cost {entry['cost']:.6e} "
            f"stop {entry['stop']:.3e} step {entry['step']:.4f} reg {entry['reg']:.1e} "
            f"gap {entry['max_gap']:.1e}")


@dataclass
class SolverSettings:
    max_iterations: int = 300
    stop_tolerance: float = 1e-9
    gap_tolerance: float = 1e-9
    reg_initial: float = 1e-9
    reg_min: float = 1e-9
    reg_max: float = 1e9
    reg_increase: float = 10.0
    reg_decrease: float = 10.0
    step_factor: float = 0.5
    min_step: float = 1e-3
    accept_step: float = 0.01  # accept when actual reduction > accept_step * expected
    accept_neg_step: float = 2.0  # accept a cost increase that closes gaps, up to this factor
    step_increase_reg: float = 0.01  # steps at or below this raise the regularisation
    step_decrease_reg: float = 0.5  # steps at or above this lower it
    verbose: bool = True
    # native: the compiled twin (wbto.solvers.native_fddp, src/native/fddp.cpp); python: this
    # module. Chosen by the caller that builds the problem (wbto.pipeline.solve.box_fddp).
    backend: str = "native"

    @classmethod
    def from_config(cls, cfg: dict) -> "SolverSettings":
        reg = cfg.get("regularization", {})
        ls = cfg.get("line_search", {})
        return cls(
            max_iterations=int(cfg.get("max_iterations", cls.max_iterations)),
            stop_tolerance=float(cfg.get("stop_tolerance", cls.stop_tolerance)),
            gap_tolerance=float(cfg.get("gap_tolerance", cls.gap_tolerance)),
            reg_initial=float(reg.get("initial", cls.reg_initial)),
            reg_min=float(reg.get("min", cls.reg_min)),
            reg_max=float(reg.get("max", cls.reg_max)),
            reg_increase=float(reg.get("increase", cls.reg_increase)),
            reg_decrease=float(reg.get("decrease", cls.reg_decrease)),
            step_factor=float(ls.get("step_factor", cls.step_factor)),
            min_step=float(ls.get("min_step", cls.min_step)),
            accept_step=float(ls.get("armijo", [cls.accept_step, cls.accept_neg_step])[0]),
            accept_neg_step=float(ls.get("armijo", [cls.accept_step, cls.accept_neg_step])[1]),
            verbose=bool(cfg.get("verbose", True)),
            backend=str(cfg.get("backend", cls.backend)))


@dataclass
class SolverResult:
    """Outcome of a solve. ``status`` is ``converged``, ``max_iterations``, ``diverged`` or
    ``numerical_failure`` (mode constrained also ``infeasible``); ``diagnostics`` describes a
    fault (:mod:`wbto.solvers.faults`), empty otherwise."""

    status: str
    xs: list
    us: list
    K: list  # (nu, ndx) feedback gains per stage
    k: list  # (nu,) feed-forward steps of the last backward pass
    iterations: int
    cost: float
    stop: float
    max_gap: float
    timings: dict  # seconds, summed over the solve: calc, calc_diff, backward, forward
    history: list = field(default_factory=list)
    message: str = ""
    diagnostics: dict = field(default_factory=dict)


class BoxFDDP:
    """Solver of a :class:`ShootingProblem` with box-bounded controls."""

    def __init__(self, problem: ShootingProblem, settings: SolverSettings | None = None):
        self.problem = problem
        self.settings = settings or SolverSettings()
        self.datas = [stage.create_data() for stage in problem.stages]
        self.terminal_data = problem.terminal.create_data()
        self.lower = [np.asarray(s.u_lower, float) for s in problem.stages]
        self.upper = [np.asarray(s.u_upper, float) for s in problem.stages]
        self.timings = dict(calc=0.0, calc_diff=0.0, backward=0.0, forward=0.0)
        self.trials_cut = 0  # trial rollouts stopped early (their partial cost was too high)
        self._tail = None  # lower bounds of the cost of knots t+1.. and the terminal (solve)

    # ----- problem evaluation ------------------------------------------------------------------
    def _calc(self, xs, us, datas, terminal_data) -> float:
        t0 = time.perf_counter()
        cost = 0.0
        for t, (stage, data, x, u) in enumerate(zip(self.problem.stages, datas, xs, us)):
            check_finite("initial", t, x=x, u=u)
            stage.calc(data, x, u)
            check_finite("initial", t, cost=data.cost, xnext=data.xnext)
            cost += data.cost
        check_finite("initial", len(xs) - 1, x=xs[-1])
        self.problem.terminal.calc(terminal_data, xs[-1])
        check_finite("initial", len(xs) - 1, terminal_cost=terminal_data.cost)
        cost += terminal_data.cost
        self.timings["calc"] += time.perf_counter() - t0
        return cost

    def _gaps(self, xs) -> list:
        state = self.problem.state
        fs = [state.difference(xs[0], self.problem.x0)]
        for data, x_next in zip(self.datas, xs[1:]):
            fs.append(state.difference(x_next, data.xnext))
        return fs

    def _calc_diff(self, xs, us) -> None:
        t0 = time.perf_counter()
        for t, (stage, data, x, u) in enumerate(zip(self.problem.stages, self.datas, xs, us)):
            stage.calc_diff(data, x, u)
            check_finite("calc_diff", t, Fx=data.Fx, Fu=data.Fu, Lx=data.Lx, Lu=data.Lu,
                         Lxx=data.Lxx, Lxu=data.Lxu, Luu=data.Luu, g=data.g, Gx=data.Gx,
                         Gu=data.Gu)
        td = self.terminal_data
        self.problem.terminal.calc_diff(td, xs[-1])
        check_finite("calc_diff", len(self.datas), Lx=td.Lx, Lxx=td.Lxx, g=td.g, Gx=td.Gx)
        self.timings["calc_diff"] += time.perf_counter() - t0

    # ----- backward pass -----------------------------------------------------------------------
    def _backward(self, us, fs, reg, feasible):
        """Riccati recursion with gaps and box-QP control steps.

        Returns (Vx, Vxx, k, K, dg, dq, stop) or raises LinAlgError when a factorisation fails
        or the value function is not finite (``self.last_failure`` says where), and
        :class:`NumericalFailure` when ``Qu`` or ``Quu`` is not finite.
        """
        t0 = time.perf_counter()
        N = self.problem.horizon
        Vx = [None] * (N + 1)
        Vxx = [None] * (N + 1)
        k = [None] * N
        K = [None] * N
        td = self.terminal_data
        Vxx[N] = td.Lxx.copy()
        Vx[N] = td.Lx.copy()
        if not feasible:
            Vx[N] = Vx[N] + Vxx[N] @ fs[N]
        dg = dq = stop = 0.0
        for t in range(N - 1, -1, -1):
            d = self.datas[t]
            if reg > 0:
                Vxx_reg = Vxx[t + 1].copy()
                Vxx_reg[np.diag_indices(Vxx_reg.shape[0])] += reg
            else:
                Vxx_reg = Vxx[t + 1]
            FxTV = d.Fx.T @ Vxx_reg
            Qx = d.Lx + d.Fx.T @ Vx[t + 1]
            Qxx = d.Lxx + FxTV @ d.Fx
            nu = d.Lu.shape[0]
            if nu == 0:
                Vx[t], Vxx[t] = Qx, 0.5 * (Qxx + Qxx.T)
                k[t] = np.zeros(0)
                K[t] = np.zeros((0, Qx.shape[0]))
            else:
                Qu = d.Lu + d.Fu.T @ Vx[t + 1]
                FuTV = d.Fu.T @ Vxx_reg
                Quu = d.Luu + FuTV @ d.Fu
                Quu[np.diag_indices(nu)] += reg
                Qux = d.Lxu.T + FuTV @ d.Fx
                check_finite("backward", t, Qu=Qu, Quu=Quu, Qux=Qux)
                try:
                    qp = solve_box_qp(Quu, Qu, self.lower[t] - us[t], self.upper[t] - us[t],
                                      check_finite=False)  # checked just above
                except LinAlgError:
                    self.last_failure = (t, "box-QP Cholesky factorisation of Quu failed")
                    raise
                except ValueError as err:  # the factorisation on non-finite input
                    raise NumericalFailure("backward", t, ["box_qp"], f"box QP at knot {t}: "
                                           f"{err}") from None
                kt = qp.du
                Kt = np.zeros((nu, Qx.shape[0]))
                if qp.free.any():
                    Kt[qp.free] = -chol_solve(qp.chol, Qux[qp.free], check_finite=False)
                k[t], K[t] = kt, Kt
                # value gradient along the closed-loop policy (Crocoddyl's form): equal to
                # Tassa's Qx + K'Quu k + K'Qu + Qux'k on free controls, consistent on clamped ones
                Vx[t] = Qx + Kt.T @ Qu
                # Hessian: Qxx + K'Quu K + K'Qux + Qux'K with K = -Quu_ff^-1 Qux_f on the free
                # rows and 0 on the clamped ones, i.e. K'Quu K = -K'Qux: one product instead of
                # four (Crocoddyl's form, Vxx = Qxx - Qxu K with its sign of K)
                Vxx_t = Qxx + Qux.T @ Kt
                Vxx[t] = 0.5 * (Vxx_t + Vxx_t.T)
                dg += Qu @ kt
                dq += kt @ Quu @ kt
                # projected gradient: drop components pushing against an active bound
                at_lower = us[t] <= self.lower[t] + 1e-10
                at_upper = us[t] >= self.upper[t] - 1e-10
                g = np.where((at_lower & (Qu > 0)) | (at_upper & (Qu < 0)), 0.0, Qu)
                stop += g @ g
            if not all_finite(Vx[t], Vxx[t]):
                self.last_failure = (t, "non-finite value function (Vx, Vxx)")
                raise LinAlgError("non-finite value function")
            if not feasible:
                Vx[t] = Vx[t] + Vxx[t] @ fs[t]
        self.timings["backward"] += time.perf_counter() - t0
        return Vx, Vxx, k, K, dg, dq, stop

    # ----- forward pass ------------------------------------------------------------------------
    def _forward(self, xs, us, fs, k, K, alpha, bound=None):
        """Trial rollout (``xs_try``, ``us_try``, cost); ``(None, None, inf)`` when it diverges
        or, with ``bound``, as soon as the cost of the knots rolled out so far plus the lower
        bounds of the rest (``cost_lower_bound`` of the models) exceeds ``bound``: the whole
        trial would be rejected."""
        t0 = time.perf_counter()
        state = self.problem.state
        datas = self.try_datas
        xs_try = [state.integrate(self.problem.x0, (alpha - 1.0) * fs[0])]
        us_try = []
        cost = 0.0
        for t, (stage, data) in enumerate(zip(self.problem.stages, datas)):
            dx = state.difference(xs[t], xs_try[t])
            u = us[t] + alpha * k[t] + K[t] @ dx
            u = _minimum(_maximum(u, self.lower[t]), self.upper[t])  # np.clip, without its wrapper
            us_try.append(u)
            stage.calc(data, xs_try[t], u)
            cost += data.cost
            if bound is not None and cost + self._tail[t] > bound:
                self.timings["forward"] += time.perf_counter() - t0
                self.trials_cut += 1
                return None, None, np.inf
            xnext = data.xnext
            if alpha != 1.0:
                xnext = state.integrate(xnext, (alpha - 1.0) * fs[t + 1])
            # a NaN or inf in the state or the cost makes this sum non-finite (so does an
            # overflow: a trial state that large is rejected too)
            if not math.isfinite(_sum(xnext, None) + data.cost):
                self.timings["forward"] += time.perf_counter() - t0
                self.trial_fault = {"knot": t, "alpha": float(alpha)}
                return None, None, np.inf
            xs_try.append(np.array(xnext))
        self.problem.terminal.calc(self.try_terminal, xs_try[-1])
        cost += self.try_terminal.cost
        self.timings["forward"] += time.perf_counter() - t0
        return xs_try, us_try, cost

    def _cost_tail(self):
        """``tail[t]`` = the sum of the cost lower bounds of knots ``t+1..N-1`` and the
        terminal model, or ``None`` when a model has none (``-inf``)."""
        prob = self.problem
        bounds = [st.cost_lower_bound() for st in prob.stages] + [prob.terminal.cost_lower_bound()]
        if not all(np.isfinite(b) for b in bounds):
            return None
        tail = np.zeros(len(prob.stages))
        acc = bounds[-1]
        for t in range(len(prob.stages) - 1, -1, -1):
            tail[t] = acc
            acc += bounds[t]
        return tail

    def _rejection_bound(self, cost, d0, d1, alpha):
        """The trial cost above which a step of a feasible iterate (no gap term: the expected
        change is known before the rollout) is rejected by the acceptance test below, plus a
        margin of 1e-9 (relative) so that only clear rejections are cut; ``None`` where every
        finite trial is accepted (``|d0| < 1e-12``)."""
        s = self.settings
        expected = alpha * (d0 + 0.5 * alpha * d1)
        if expected >= 0:
            if abs(d0) < 1e-12:
                return None
            bound = cost - s.accept_step * expected
        else:
            bound = cost - s.accept_neg_step * expected
        return bound + 1e-9 * max(abs(cost), 1.0)

    def _update_regularization(self, reg, alpha, accepted) -> float:
        """Raise ``reg`` after a small or rejected step, lower it after a large one."""
        s = self.settings
        if alpha <= s.step_increase_reg or not accepted:
            return min(max(reg * s.reg_increase, s.reg_min), s.reg_max * 10)
        if alpha >= s.step_decrease_reg:
            return max(reg / s.reg_decrease, s.reg_min)
        return reg

    def _accept(self, xs_try, us_try, alpha, feasible):
        """Take the trial trajectory: swap the data buffers, recompute the gaps.

        Returns (xs, us, gaps, max gap, feasible). A full step closes every gap, and a feasible
        trajectory stays feasible under the nonlinear rollout."""
        self.datas, self.try_datas = self.try_datas, self.datas
        self.terminal_data, self.try_terminal = self.try_terminal, self.terminal_data
        fs = self._gaps(xs_try)
        max_gap = max(float(np.max(np.abs(f))) for f in fs)
        tol = self.settings.gap_tolerance
        feasible = feasible or alpha == 1.0 or max_gap < tol
        if feasible and max_gap < tol:
            fs = [np.zeros_like(f) for f in fs]
        return xs_try, us_try, fs, max_gap, feasible

    def _guess_as_given(self, xs_init, us_init):
        """(xs, us) to report when the start itself fails: the given guess, else ``x0`` at every
        knot and zero controls."""
        prob = self.problem
        xs = [np.asarray(x, float) for x in xs_init] if xs_init is not None \
            else [np.array(prob.x0, float)] * (prob.horizon + 1)
        us = [np.asarray(u, float) for u in us_init] if us_init is not None \
            else [np.zeros(st.nu) for st in prob.stages]
        return xs, us

    def _start(self, xs_init, us_init):
        """Initial trajectory: controls clamped to the box, states given or rolled out; evaluates
        it and returns (xs, us, cost, gaps, max gap, feasible)."""
        prob = self.problem
        if us_init is None:
            us_init = [np.zeros(st.nu) for st in prob.stages]
        us = [np.clip(np.asarray(u, float), lo, hi)
              for u, lo, hi in zip(us_init, self.lower, self.upper)]
        xs = [np.asarray(x, float).copy() for x in xs_init] if xs_init is not None \
            else prob.rollout(us)
        self.try_datas = [stage.create_data() for stage in prob.stages]
        self.try_terminal = prob.terminal.create_data()
        cost = self._calc(xs, us, self.datas, self.terminal_data)
        fs = self._gaps(xs)
        max_gap = max(float(np.max(np.abs(f))) for f in fs)
        return xs, us, cost, fs, max_gap, max_gap < self.settings.gap_tolerance

    # ----- main loop ---------------------------------------------------------------------------
    def _diverged_diagnostics(self, it) -> dict:
        """Diagnostics of a solve whose regularisation exceeded its maximum: the last failed
        factorisation (knot, reason) or, after rejected steps, the last non-finite trial."""
        knot, reason = getattr(self, "last_failure", (None, "rejected steps"))
        diag = {"iteration": int(it), "knot": knot, "where": "backward" if knot is not None
                else "forward", "nonfinite": ["Vx"] if "value function" in reason else [],
                "message": f"regularisation exceeded its maximum; last failure: {reason}"
                           + ("" if knot is None else f" at knot {knot}")}
        if getattr(self, "trial_fault", None):
            diag["last_nonfinite_trial"] = dict(self.trial_fault)
        return diag

    def solve(self, xs_init=None, us_init=None, callback=None) -> SolverResult:
        s = self.settings
        prob = self.problem
        k = [np.zeros(st.nu) for st in prob.stages]
        K = [np.zeros((st.nu, st.ndx)) for st in prob.stages]
        history, it = [], 0
        start = time.perf_counter()
        self.last_failure, self.trial_fault = (None, "rejected steps"), None
        try:
            check_settings(s, SETTINGS_CHECKED)
            xs, us, cost, fs, max_gap, feasible = self._start(xs_init, us_init)
        except NumericalFailure as err:
            xs, us = self._guess_as_given(xs_init, us_init)
            self.timings["total"] = time.perf_counter() - start
            return SolverResult(status=NUMERICAL_FAILURE, xs=xs, us=us, K=K, k=k, iterations=0,
                                cost=float("nan"), stop=float("nan"), max_gap=float("nan"),
                                timings=dict(self.timings), history=history, message=err.text,
                                diagnostics=err.diagnostics(0))
        reg = s.reg_initial
        N = prob.horizon
        self._tail = self._cost_tail()
        status, message, stop = "max_iterations", "", np.inf
        diagnostics = {}
        need_diff = True
        try:
            for it in range(1, s.max_iterations + 1):
                if need_diff:
                    self._calc_diff(xs, us)
                while True:
                    try:
                        Vx, Vxx, k, K, dg_u, dq_u, stop = self._backward(us, fs, reg, feasible)
                        break
                    except LinAlgError:
                        reg = max(reg * s.reg_increase, s.reg_min)
                        if reg > s.reg_max:
                            status, message = "diverged", "regularisation exceeded its maximum"
                            break
                if status == "diverged":
                    diagnostics = self._diverged_diagnostics(it)
                    break
                check_finite("backward", None, stop=stop, dg=dg_u, dq=dq_u)
                if feasible and stop < s.stop_tolerance:
                    status = "converged"
                    it -= 1  # this iteration only verified the criterion
                    break
                # expected-improvement model (Crocoddyl's FDDP, signs for u = u + alpha k + K dx)
                d0_base = -dg_u
                d1_base = -dq_u
                if not feasible:
                    for t in range(N + 1):
                        d0_base -= Vx[t] @ fs[t]
                        d1_base += fs[t] @ Vxx[t] @ fs[t]
                alpha = 1.0
                accepted = False
                while alpha >= s.min_step:
                    bound = (self._rejection_bound(cost, d0_base, d1_base, alpha)
                             if feasible and self._tail is not None else None)
                    with np.errstate(all="ignore"):  # diverging trials are rejected below
                        xs_try, us_try, cost_try = self._forward(xs, us, fs, k, K, alpha,
                                                                 bound)
                    if xs_try is not None and np.isfinite(cost_try):
                        dv = 0.0
                        if not feasible:
                            for t in range(N + 1):
                                dx = prob.state.difference(xs[t], xs_try[t])  # xs_try ⊖ xs
                                dv += fs[t] @ (Vxx[t] @ dx)
                        d0, d1 = d0_base + dv, d1_base - 2.0 * dv
                        expected = alpha * (d0 + 0.5 * alpha * d1)
                        actual = cost - cost_try
                        if expected >= 0:
                            ok = abs(d0) < 1e-12 or actual > s.accept_step * expected
                        else:
                            ok = actual > s.accept_neg_step * expected
                        if ok:
                            accepted = True
                            break
                    alpha *= s.step_factor
                if accepted:
                    xs, us, fs, max_gap, feasible = self._accept(xs_try, us_try, alpha, feasible)
                    cost = cost_try
                    need_diff = True
                else:
                    need_diff = False
                reg = self._update_regularization(reg, alpha, accepted)
                entry = dict(iteration=it, cost=float(cost), stop=float(stop),
                             step=float(alpha if accepted else 0.0), reg=float(reg),
                             max_gap=float(max_gap))
                history.append(entry)
                if s.verbose:
                    print(iteration_line(entry), file=sys.stderr, flush=True)
                if callback is not None:
                    callback(entry)
                if reg > s.reg_max:
                    status, message = "diverged", "regularisation exceeded its maximum"
                    self.last_failure = (None, "rejected steps")
                    diagnostics = self._diverged_diagnostics(it)
                    break
            else:
                message = f"no convergence within {s.max_iterations} iterations"
        except NumericalFailure as err:
            status, message, diagnostics = NUMERICAL_FAILURE, err.text, err.diagnostics(it)
        if status == "converged":
            message = STOP_CRITERION
        self.timings["total"] = time.perf_counter() - start
        return SolverResult(status=status, xs=xs, us=us, K=K, k=k, iterations=it,
                            cost=float(cost), stop=float(stop), max_gap=float(max_gap),
                            timings=dict(self.timings), history=history, message=message,
                            diagnostics=diagnostics)
