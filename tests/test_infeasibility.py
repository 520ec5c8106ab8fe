"""Infeasibility verdicts of mode constrained (wbto.solvers.feasibility) against exact answers.

A double integrator that must reach a position with a speed limit: linear dynamics and rows, so
feasibility is decided exactly by an LP over the whole horizon and the smallest squared
violation by a convex QP. The speed limit is loosened step by step across the threshold: every
feasible instance converges, every infeasible one is certified with the QP's minimum.
"""
import numpy as np
import pytest
from wbto.solvers.qp_backend import proxqp  # the scalar build, as the solver uses it
from scipy.optimize import linprog

from wbto.solvers import EuclideanSpace, ShootingProblem
from wbto.solvers.constrained import ConstrainedFDDP, ConstrainedSettings
from wbto.solvers.feasibility import minimum_violation, violation_report
from wbto.solvers.lq import ConstrainedLQStage, LQTerminal

from test_solver_constrained import whole_horizon_qp

N, DT, U_MAX, P_MIN = 20, 0.1, 1.0, 1.0


def reach(v_max):
    """From rest at 0: |v| <= v_max at every knot, |u| <= U_MAX, p >= P_MIN at knot N - 1."""
    A = np.array([[1.0, DT], [0.0, 1.0]])
    B = np.array([[0.5 * DT * DT], [DT]])
    Q, R, S = np.diag([1e-2, 1e-2]) * DT, np.array([[1e-2]]) * DT, np.zeros((2, 1))
    stages = []
    for k in range(N):
        D, lo, hi = [[0.0, 1.0]], [-v_max], [v_max]
        if k == N - 1:
            D.append([1.0, 0.0])
            lo.append(P_MIN)
            hi.append(np.inf)
        stages.append(ConstrainedLQStage(A, B, np.zeros(2), Q, R, S, np.zeros(2), np.zeros(1),
                                         [-U_MAX], [U_MAX], D=D, E=np.zeros((len(D), 1)),
                                         g_lower=lo, g_upper=hi))
    return ShootingProblem(np.zeros(2), tuple(stages), LQTerminal(np.eye(2) * 1e-2,
                                                                  np.zeros(2)),
                           EuclideanSpace(2))


def lp_feasible(v_max) -> bool:
    """Exact feasibility by an LP in the controls (states are linear in them)."""
    # p_k, v_k as linear functions of u: v_k = DT sum_{j<k} u_j, p_k = sum_{j<k} (...)
    rows, lo, hi = [], [], []
    for k in range(1, N):
        v = np.array([DT if j < k else 0.0 for j in range(N)])
        rows.append(v)
        lo.append(-v_max)
        hi.append(v_max)
    p = np.array([(0.5 * DT * DT + DT * DT * (N - 2 - j)) if j < N - 1 else 0.0
                  for j in range(N)])
    rows.append(p)
    lo.append(P_MIN)
    hi.append(np.inf)
    Arows = np.array(rows)
    A_ub = np.vstack([Arows[np.isfinite(hi)], -Arows])
    b_ub = np.concatenate([np.array(hi)[np.isfinite(hi)], -np.array(lo)])
    lp = linprog(np.zeros(N), A_ub=A_ub, b_ub=b_ub, bounds=[(-U_MAX, U_MAX)] * N,
                 method="highs")
    return lp.status == 0


def qp_minimum_violation(v_max) -> float:
    """min 0.5 |s|^2 over u, slacks s >= 0 with the rows relaxed by s: the smallest V."""
    prob = reach(v_max)
    xs0 = prob.rollout([np.zeros(1)] * N)
    # rows as affine functions of u (the dynamics are linear): g = G u + g0
    G, g0, lo, hi = [], [], [], []
    for k, st in enumerate(prob.stages):
        for i in range(st.nc):
            row = np.zeros(N)
            for j in range(N):
                du = [np.zeros(1)] * N
                du[j] = np.ones(1)
                row[j] = (st.D[i] @ prob.rollout(du)[k]) - st.D[i] @ xs0[k]
            G.append(row)
            g0.append(st.D[i] @ xs0[k])
            lo.append(st.g_lower[i])
            hi.append(st.g_upper[i])
    G, g0, lo, hi = map(np.array, (G, g0, lo, hi))
    m = len(g0)
    n = N + m
    H = np.zeros((n, n))
    H[N:, N:] = np.eye(m)
    C = np.hstack([G, -np.eye(m)])       # G u - s <= hi - g0
    C2 = np.hstack([G, np.eye(m)])       # G u + s >= lo - g0
    Call = np.vstack([C, C2])
    l = np.concatenate([np.full(m, -1e20), np.where(np.isfinite(lo), lo - g0, -1e20)])
    u = np.concatenate([np.where(np.isfinite(hi), hi - g0, 1e20), np.full(m, 1e20)])
    qp = proxqp.dense.QP(n, 0, 2 * m, True)
    qp.settings.eps_abs = 1e-12
    qp.settings.eps_rel = 0.0
    qp.init(H, np.zeros(n), None, None, Call, l, u,
            np.concatenate([np.full(N, -U_MAX), np.zeros(m)]),
            np.concatenate([np.full(N, U_MAX), np.full(m, 1e20)]))
    qp.solve()
    s = np.array(qp.results.x)[N:]
    return 0.5 * float(s @ s)


def settings(**kw):
    return ConstrainedSettings(verbose=False, stop_tolerance=1e-16, violation_tolerance=1e-8,
                               max_iterations=100, **kw)


V_MAX = [0.3, 0.4, 0.45, 0.5, 0.6, 0.8, 1.2]


def test_loosened_speed_limit_verdicts():
    """Loosened step by step across the LP's threshold: feasible -> converged (never
    infeasible), infeasible -> certified, with the QP's minimum squared violation."""
    verdicts = []
    for v_max in V_MAX:
        feasible = lp_feasible(v_max)
        prob = reach(v_max)
        # tight relative stationarity: the minimiser itself, compared with the QP below
        res = ConstrainedFDDP(prob, settings(feasibility_stationarity=1e-14)).solve(
            None, [np.zeros(1)] * N)
        verdicts.append((v_max, feasible, res.status))
        if feasible:
            assert res.status == "converged", (v_max, res.status, res.message)
            assert res.max_violation < 1e-8
            xs_ref, us_ref = whole_horizon_qp(prob)  # the optimum, not only a feasible point
            assert np.max(np.abs(np.array(res.us) - np.array(us_ref))) < 1e-5
        else:
            assert res.status == "infeasible", (v_max, res.status, res.message)
            f = res.feasibility
            assert f["verdict"] == "infeasible"
            assert f["objective"] == pytest.approx(qp_minimum_violation(v_max), rel=1e-6)
            mv = f["minimum_violation"]
            assert mv["max_violation"] > 1e-3
            assert set(mv["per_kind"]) == {"bound"}
            assert N - 1 in mv["violated_knots"]  # the position row cannot be met
            assert "cannot be met" in res.message and "stationary point" in res.message
    # the instances span the threshold
    assert {f for _, f, _ in verdicts} == {True, False}, verdicts


def test_minimum_violation_finds_a_feasible_point_of_a_feasible_problem():
    """From the zero-control rollout (violating the position row) the minimum-violation solve
    reaches a feasible point (verdict ``feasible``: a restoration point)."""
    prob = reach(0.8)
    us = [np.zeros(1)] * N
    xs = prob.rollout(us)
    assert violation_report(prob, xs, us)["max_violation"] == pytest.approx(P_MIN)
    mv = minimum_violation(prob, settings(), xs, us)
    assert mv["verdict"] == "feasible"
    assert mv["report"]["max_violation"] <= 1e-8


def test_knot0_state_violation_is_infeasible_whatever_the_controls():
    """A speed row violated by x_0 itself: infeasible, and the report names knot 0."""
    prob = reach(0.8)
    prob = ShootingProblem(np.array([0.0, 1.0]), prob.stages, prob.terminal, prob.state)
    res = ConstrainedFDDP(prob, settings()).solve(None, [np.zeros(1)] * N)
    assert res.status == "infeasible"
    assert 0 in res.feasibility["minimum_violation"]["violated_knots"]
    assert res.feasibility["minimum_violation"]["worst"][0][0] == 0


def test_equality_row_met_exactly_keeps_its_curvature():
    """The minimum-violation Hessian G' D G counts an equality row also where it is met exactly
    (its dist^2 = (g - c)^2 is smooth), an inequality row only outside its interval."""
    from wbto.solvers.feasibility import ViolationStage
    A, B = np.eye(2), np.array([[0.0], [1.0]])
    stage = ConstrainedLQStage(A, B, np.zeros(2), np.eye(2), np.eye(1), np.zeros((2, 1)),
                               np.zeros(2), np.zeros(1), [-1.0], [1.0],
                               D=[[1.0, 0.0], [0.0, 1.0]], E=[[0.0], [2.0]],
                               g_lower=[0.5, -1.0], g_upper=[0.5, 1.0])
    wrapped = ViolationStage(stage, [True, True])
    data = wrapped.create_data()
    x, u = np.array([0.5, 0.2]), np.array([0.1])   # row 0 met exactly, row 1 inside
    wrapped.calc(data, x, u)
    wrapped.calc_diff(data, x, u)
    assert data.cost == 0.0
    np.testing.assert_array_equal(data.Lx, np.zeros(2))
    np.testing.assert_array_equal(data.Lxx, [[1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(data.Luu, np.zeros((1, 1)))
    x = np.array([0.7, 1.5])                        # row 0 off by 0.2, row 1 above by 0.7
    wrapped.calc(data, x, u)
    wrapped.calc_diff(data, x, u)
    np.testing.assert_allclose(data.Lx, [0.2, 0.7])
    np.testing.assert_allclose(data.Lxx, np.eye(2))
    np.testing.assert_allclose(data.Luu, [[4.0]])
    np.testing.assert_allclose(data.Lu, [1.4])


def test_al_rows_without_penalty_weight_get_the_initial_penalty_once_violated():
    """A cold start gives rows without a penalty weight rho = 1e-12 (the first AL subproblem is
    the penalty problem). Once such a row is violated it gets al_penalty_initial: the phase
    then meets the rows within a few outer iterations (growing from 1e-12 by the penalty factor
    stalled: measured on the cold Talos walk)."""
    from wbto.solvers.augmented import augmented_lagrangian_phase
    prob = reach(1.2)                      # feasible (the LP says so)
    assert lp_feasible(1.2)
    us = [np.zeros(1)] * N
    xs = prob.rollout(us)
    floor = [np.full(st.nc, 1e-12) for st in prob.stages] + [np.zeros(0)]
    s = settings(al_penalty_initial=10.0, al_violation_tolerance=1e-4, al_stall_outer=4)
    al = augmented_lagrangian_phase(prob, s, xs, us, rho_rows=floor)
    first = al["history"][0]["max_violation"]
    assert first > 0.1                     # the first subproblem ignores the rows
    assert al["status"] == "converged", al["history"]
    assert al["max_violation"] <= 1e-4
    rho = np.concatenate([r for r in al["multipliers"].rho if r.size])
    assert rho.max() >= 10.0
