"""Box-FDDP against closed-form solutions of linear-quadratic problems."""
import numpy as np
import pytest
from scipy.optimize import minimize

from wbto.solvers import BoxFDDP, EuclideanSpace, ShootingProblem, SolverSettings
from wbto.solvers.lq import LQStage, LQTerminal


def random_lq(seed, N=20, nx=4, nu=2, bounds=None):
    rng = np.random.default_rng(seed)
    stages = []
    for _ in range(N):
        A = np.eye(nx) + 0.1 * rng.standard_normal((nx, nx))
        B = 0.5 * rng.standard_normal((nx, nu))
        c = 0.1 * rng.standard_normal(nx)
        L = rng.standard_normal((nx + nu, nx + nu))
        H = L @ L.T + 0.5 * np.eye(nx + nu)
        Q, R, S = H[:nx, :nx], H[nx:, nx:], H[:nx, nx:]
        q, r = rng.standard_normal(nx), rng.standard_normal(nu)
        lo, hi = (None, None) if bounds is None else (-bounds * np.ones(nu), bounds * np.ones(nu))
        stages.append(LQStage(A, B, c, Q, R, S, q, r, lo, hi))
    QN = np.eye(nx) * 2.0
    x0 = rng.standard_normal(nx)
    return ShootingProblem(x0, tuple(stages), LQTerminal(QN, rng.standard_normal(nx)),
                           EuclideanSpace(nx))


def kkt_solution(prob):
    """Whole-horizon equality-constrained QP solved at once (sparse KKT, dense here)."""
    N, nx, nu = prob.horizon, prob.state.nx, prob.stages[0].nu
    nz = (N + 1) * nx + N * nu
    H = np.zeros((nz, nz)); g = np.zeros(nz)
    ix = lambda k: slice(k * nx, (k + 1) * nx)
    iu = lambda k: slice((N + 1) * nx + k * nu, (N + 1) * nx + (k + 1) * nu)
    Aeq = np.zeros(((N + 1) * nx, nz)); beq = np.zeros((N + 1) * nx)
    Aeq[ix(0), ix(0)] = np.eye(nx); beq[ix(0)] = prob.x0
    for k, s in enumerate(prob.stages):
        H[ix(k), ix(k)] += s.Q; H[iu(k), iu(k)] += s.R
        H[ix(k), iu(k)] += s.S; H[iu(k), ix(k)] += s.S.T
        g[ix(k)] += s.q; g[iu(k)] += s.r
        row = slice((k + 1) * nx, (k + 2) * nx)
        Aeq[row, ix(k + 1)] = np.eye(nx); Aeq[row, ix(k)] = -s.A; Aeq[row, iu(k)] = -s.B
        beq[row] = s.c
    H[ix(N), ix(N)] += prob.terminal.Q; g[ix(N)] += prob.terminal.q
    m = Aeq.shape[0]
    KKT = np.block([[H, Aeq.T], [Aeq, np.zeros((m, m))]])
    z = np.linalg.solve(KKT, np.concatenate([-g, beq]))[:nz]
    xs = [z[ix(k)] for k in range(N + 1)]
    us = [z[iu(k)] for k in range(N)]
    return xs, us


def quiet(**kw):
    return SolverSettings(verbose=False, **kw)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ddp_equals_kkt_solution(seed):
    prob = random_lq(seed)
    xs_ref, us_ref = kkt_solution(prob)
    res = BoxFDDP(prob, quiet(stop_tolerance=1e-20)).solve()
    assert res.status == "converged"
    assert np.max(np.abs(np.array(res.us) - np.array(us_ref))) < 1e-8
    assert np.max(np.abs(np.array(res.xs) - np.array(xs_ref))) < 1e-8
    assert res.iterations <= 2  # a Newton step solves an LQ problem


def test_infeasible_start_closes_gaps():
    prob = random_lq(3)
    xs_ref, us_ref = kkt_solution(prob)
    rng = np.random.default_rng(7)
    xs0 = [x + rng.standard_normal(x.shape) for x in xs_ref]
    res = BoxFDDP(prob, quiet(stop_tolerance=1e-20)).solve(xs_init=xs0)
    assert res.status == "converged" and res.max_gap < 1e-12
    assert np.max(np.abs(np.array(res.us) - np.array(us_ref))) < 1e-8


def test_box_bounds_hold_and_match_reference():
    bound = 0.3
    prob = random_lq(4, N=8, nx=3, nu=2, bounds=bound)
    res = BoxFDDP(prob, quiet(stop_tolerance=1e-18, max_iterations=200)).solve()
    us = np.array(res.us)
    assert res.status == "converged"
    assert np.all(us <= bound + 1e-12) and np.all(us >= -bound - 1e-12)
    assert np.any(np.isclose(np.abs(us), bound))  # the bounds are active

    def total_cost(u_flat):
        uu = u_flat.reshape(prob.horizon, -1)
        xs = prob.rollout(uu)
        c = sum(0.5 * x @ s.Q @ x + 0.5 * u @ s.R @ u + x @ s.S @ u + s.q @ x + s.r @ u
                for s, x, u in zip(prob.stages, xs, uu))
        return c + 0.5 * xs[-1] @ prob.terminal.Q @ xs[-1] + prob.terminal.q @ xs[-1]

    ref = minimize(total_cost, np.zeros(us.size), method="L-BFGS-B",
                   bounds=[(-bound, bound)] * us.size, options=dict(ftol=1e-15, gtol=1e-12,
                                                                    maxiter=10000))
    assert res.cost <= ref.fun + 1e-9
    assert np.max(np.abs(us.ravel() - ref.x)) < 1e-5
