"""Constrained DDP (mode ``constrained``) against whole-horizon references on small problems."""
import numpy as np
import pytest
from wbto.solvers.qp_backend import proxqp  # the scalar build, as the solver uses it
from scipy.optimize import minimize

from wbto.solvers import EuclideanSpace, ShootingProblem, StageModel, TerminalModel
from wbto.solvers.constrained import ConstrainedFDDP, ConstrainedSettings
from wbto.solvers.lq import ConstrainedLQStage, LQTerminal


def double_integrator(N=30, dt=0.1, x_max=None, v_max=0.6, u_max=1.0, mixed=False):
    """Point mass from rest at 0 to 1: x = (p, v), u = force, bounds on v, u (and p + v)."""
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([[0.5 * dt * dt], [dt]])
    Q, R, S = np.diag([1.0, 0.1]) * dt, np.array([[0.01]]) * dt, np.zeros((2, 1))
    target = np.array([1.0, 0.0])
    stages = []
    for _ in range(N):
        D = [[0.0, 1.0]]
        E = [[0.0]]
        lo, hi = [-v_max], [v_max]
        if mixed:  # a row that mixes state and control
            D.append([0.0, 1.0])
            E.append([dt])
            lo.append(-np.inf)
            hi.append(0.5)
        stages.append(ConstrainedLQStage(A, B, np.zeros(2), Q, R, S, -Q @ target, np.zeros(1),
                                         [-u_max], [u_max], D=D, E=E, g_lower=lo, g_upper=hi))
    QN = np.diag([100.0, 100.0])
    return ShootingProblem(np.zeros(2), tuple(stages), LQTerminal(QN, -QN @ target),
                           EuclideanSpace(2))


def whole_horizon_qp(prob):
    """The whole problem as one QP (dynamics as equalities), solved by ProxQP."""
    N, nx, nu = prob.horizon, prob.state.nx, prob.stages[0].nu
    nz = (N + 1) * nx + N * nu
    ix = lambda k: slice(k * nx, (k + 1) * nx)
    iu = lambda k: slice((N + 1) * nx + k * nu, (N + 1) * nx + (k + 1) * nu)
    H, g = np.zeros((nz, nz)), np.zeros(nz)
    Aeq, beq = np.zeros(((N + 1) * nx, nz)), np.zeros((N + 1) * nx)
    Aeq[ix(0), ix(0)] = np.eye(nx)
    beq[ix(0)] = prob.x0
    C, lo, hi = [], [], []
    lbox, ubox = np.full(nz, -1e20), np.full(nz, 1e20)
    for k, s in enumerate(prob.stages):
        H[ix(k), ix(k)] += s.Q
        H[iu(k), iu(k)] += s.R
        g[ix(k)] += s.q
        g[iu(k)] += s.r
        row = slice((k + 1) * nx, (k + 2) * nx)
        Aeq[row, ix(k + 1)] = np.eye(nx)
        Aeq[row, ix(k)] = -s.A
        Aeq[row, iu(k)] = -s.B
        beq[row] = s.c
        lbox[iu(k)], ubox[iu(k)] = s.u_lower, s.u_upper
        for i in range(s.nc):
            c = np.zeros(nz)
            c[ix(k)], c[iu(k)] = s.D[i], s.E[i]
            C.append(c)
            lo.append(max(s.g_lower[i], -1e20))
            hi.append(min(s.g_upper[i], 1e20))
    H[ix(N), ix(N)] += prob.terminal.Q
    g[ix(N)] += prob.terminal.q
    qp = proxqp.dense.QP(nz, Aeq.shape[0], len(C), True)
    qp.settings.eps_abs = 1e-12
    qp.settings.eps_rel = 0.0
    qp.init(H, g, Aeq, beq, np.array(C), np.array(lo), np.array(hi), lbox, ubox)
    qp.solve()
    z = qp.results.x
    return [z[ix(k)] for k in range(N + 1)], [z[iu(k)] for k in range(N)]


def settings(**kw):
    return ConstrainedSettings(verbose=False, stop_tolerance=1e-18, violation_tolerance=1e-10,
                               max_iterations=200, **kw)


def shooting_cost(prob, u) -> float:
    """Total cost of the rollout of the scalar controls ``u`` (N,) from ``x0`` (single shooting),
    the objective of the SLSQP references."""
    xs = prob.rollout([np.array([v]) for v in u])
    c = 0.0
    for s, x, v in zip(prob.stages, xs, u):
        d = s.create_data()
        s.calc(d, x, np.array([v]))
        c += d.cost
    d = prob.terminal.create_data()
    prob.terminal.calc(d, xs[-1])
    return c + d.cost


@pytest.mark.parametrize("mixed", [False, True])
def test_matches_whole_horizon_qp(mixed):
    prob = double_integrator(mixed=mixed)
    xs_ref, us_ref = whole_horizon_qp(prob)
    us0 = [np.zeros(1) for _ in range(prob.horizon)]
    res = ConstrainedFDDP(prob, settings()).solve(None, us0)
    assert res.status == "converged", res.message
    us, xs = np.array(res.us), np.array(res.xs)
    assert np.max(np.abs(us - np.array(us_ref))) < 1e-6
    assert np.max(np.abs(xs - np.array(xs_ref))) < 1e-6
    # the bounds are active somewhere and hold everywhere
    v = xs[1:-1, 1]
    active = (xs[:-1, 1] + 0.1 * us[:, 0]).max() if mixed else v.max()
    assert np.isclose(active, 0.5 if mixed else 0.6, atol=1e-8)
    assert np.all(np.abs(v) <= 0.6 + 1e-8) and np.all(np.abs(us) <= 1.0 + 1e-8)
    assert res.max_violation < 1e-8 and res.max_gap < 1e-12


def test_infeasible_bounds_are_reported():
    """A velocity bound the force limit cannot meet from the initial state: status infeasible."""
    prob = double_integrator(N=10, u_max=0.1)
    x0 = np.array([0.0, 1.0])  # starts above v_max = 0.6, brakes at most 0.01 m/s per knot
    prob = ShootingProblem(x0, prob.stages, prob.terminal, prob.state)
    res = ConstrainedFDDP(prob, settings()).solve(None, [np.zeros(1)] * prob.horizon)
    assert res.status == "infeasible"
    assert res.max_violation > 1e-3
    assert res.diagnostics["violation_per_kind"]["bound"] > 1e-3
    assert "cannot be met" in res.message


class Pendulum(StageModel):
    """Torque-limited pendulum, x = (theta, omega), symplectic Euler; swing-up cost."""

    def __init__(self, dt, u_max, weight_u=1e-2, g=9.81, damping=0.1):
        self.dt, self.u_max, self.wu, self.g, self.c = dt, u_max, weight_u, g, damping
        self.nx = self.ndx = 2
        self.nu = 1

    @property
    def u_lower(self):
        return np.array([-self.u_max])

    @property
    def u_upper(self):
        return np.array([self.u_max])

    def calc(self, data, x, u):
        th, om = x
        acc = -self.g * np.sin(th) - self.c * om + u[0]
        om2 = om + self.dt * acc
        data.xnext = np.array([th + self.dt * om2, om2])
        data.cost = self.dt * (0.5 * self.wu * u[0] ** 2 + 0.5 * 0.1 * (th - np.pi) ** 2)

    def calc_diff(self, data, x, u):
        th, om = x
        dt = self.dt
        dacc = np.array([-self.g * np.cos(th), -self.c])
        Fv = np.array([0.0, 1.0]) + dt * dacc
        data.Fx = np.array([[1.0 + dt * dt * dacc[0], dt * Fv[1]], Fv])
        data.Fu = np.array([[dt * dt], [dt]])
        data.Lx = dt * np.array([0.1 * (th - np.pi), 0.0])
        data.Lu = dt * np.array([self.wu * u[0]])
        data.Lxx = dt * np.diag([0.1, 0.0])
        data.Luu = dt * np.array([[self.wu]])
        data.Lxu = np.zeros((2, 1))


class PendulumTerminal(TerminalModel):
    nx = ndx = 2

    def calc(self, data, x):
        data.cost = 50.0 * ((x[0] - np.pi) ** 2 + 0.1 * x[1] ** 2)

    def calc_diff(self, data, x):
        data.Lx = np.array([100.0 * (x[0] - np.pi), 10.0 * x[1]])
        data.Lxx = np.diag([100.0, 10.0])


def test_torque_limited_swing_up_matches_nlp_solver():
    N, dt, u_max = 40, 0.05, 3.0
    prob = ShootingProblem(np.zeros(2), tuple(Pendulum(dt, u_max) for _ in range(N)),
                           PendulumTerminal(), EuclideanSpace(2))
    res = ConstrainedFDDP(prob, settings()).solve(None, [np.zeros(1)] * N)
    assert res.status == "converged", res.message
    us = np.array(res.us).ravel()
    assert np.isclose(np.abs(us).max(), u_max)  # the limit is active

    def total(u):
        return shooting_cost(prob, u)

    ref = minimize(total, us + 1e-3, method="SLSQP", bounds=[(-u_max, u_max)] * N,
                   options=dict(ftol=1e-16, maxiter=2000))
    assert res.cost <= ref.fun + 1e-9
    assert np.max(np.abs(us - ref.x)) < 1e-6


def test_tests_run_on_the_solvers_proxqp_build():
    """The test process solves with the same ProxQP build as the workflow (the scalar one that
    wbto.solvers.qp_backend pins), whatever a test module imported first."""
    import proxsuite

    from wbto.solvers.qp_backend import BUILD

    assert BUILD == "proxsuite_pywrap"
    assert proxsuite.proxqp is proxqp


def test_proxsuite_imported_first_is_reported():
    """A process that imported proxsuite before wbto keeps proxsuite's own (AVX) build where the
    CPU has one: wbto says so (RuntimeWarning) instead of silently solving non-reproducibly."""
    import subprocess
    import sys

    code = ("import warnings; warnings.simplefilter('always'); import proxsuite; "
            "import wbto.solvers.qp_backend as q; print(q.BUILD)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    build = out.stdout.strip()
    if build == "proxsuite_pywrap":
        pytest.skip("proxsuite's default build on this CPU is the scalar one: nothing to report")
    assert "RuntimeWarning" in out.stderr and build in out.stderr
