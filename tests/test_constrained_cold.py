"""Cold start of mode ``constrained`` (issue 8): the augmented-Lagrangian phase
(``wbto.solvers.augmented``) followed by the stagewise-QP solve reaches the optimum that a
whole-horizon NLP solver (SLSQP) finds, and the optimum of the warm-started (penalty) solve."""
import numpy as np
import pytest
import yaml
from scipy.optimize import minimize

from conftest import ROOT
from test_solver_constrained import Pendulum, PendulumTerminal, shooting_cost
from wbto.config import load_config
from wbto.pipeline.generate import describe
from wbto.pipeline.solve import solve_description
from wbto.solvers import EuclideanSpace, ShootingProblem
from wbto.solvers.constrained import ConstrainedFDDP, ConstrainedSettings

W_MAX = 2.0  # (rad/s) velocity limit of the pendulum


class LimitedPendulum(Pendulum):
    """Torque-limited swing-up with the velocity row ``|omega| <= W_MAX`` at every knot (a pure
    state row: the QP of the previous knot enforces it through the linearised dynamics)."""

    nc = 1
    g_lower, g_upper, g_kinds = np.array([-W_MAX]), np.array([W_MAX]), ("joint_velocity",)

    def calc(self, data, x, u):
        super().calc(data, x, u)
        data.g = np.array([x[1]])

    def calc_diff(self, data, x, u):
        super().calc_diff(data, x, u)
        data.Gx, data.Gu = np.array([[0.0, 1.0]]), np.zeros((1, 1))


def pendulum(N=40, dt=0.05, u_max=3.0):
    return ShootingProblem(np.zeros(2), tuple(LimitedPendulum(dt, u_max) for _ in range(N)),
                           PendulumTerminal(), EuclideanSpace(2))


def slsqp(prob, u0, u_max):
    """The whole problem over the controls (single shooting), velocity rows as inequalities."""
    N = prob.horizon

    def total(u):
        return shooting_cost(prob, u)

    def rows(u):  # W_MAX -+ omega_k >= 0, k = 1..N
        om = np.array([x[1] for x in prob.rollout([np.array([v]) for v in u])[1:]])
        return np.concatenate([W_MAX - om, W_MAX + om])

    return minimize(total, u0, method="SLSQP", bounds=[(-u_max, u_max)] * N,
                    constraints=[{"type": "ineq", "fun": rows}],
                    options=dict(ftol=1e-16, maxiter=2000))


N_PENDULUM, U_MAX = 40, 3.0


def cold_solve(start, method):
    """(problem, result): the cold constrained solve of the limited pendulum from ``start``
    with ``globalisation: method``."""
    N = N_PENDULUM
    prob = pendulum(N, u_max=U_MAX)
    us0 = [np.zeros(1)] * N
    # nominal: states interpolated from rest to upright (gaps, so `auto` runs the AL phase);
    # rollout: the states of the zero torques (no gaps)
    xs0 = [np.array([np.pi * k / N, 0.0]) for k in range(N + 1)] if start == "nominal" else None
    s = ConstrainedSettings(verbose=False, stop_tolerance=1e-18, violation_tolerance=1e-10,
                            max_iterations=200, globalisation=method)
    return prob, ConstrainedFDDP(prob, s).solve(xs0, us0)


@pytest.fixture(scope="module")
def cold_solves():
    """:func:`cold_solve` once per (start, method) and module."""
    solved = {}

    def get(start, method):
        if (start, method) not in solved:
            solved[(start, method)] = cold_solve(start, method)
        return solved[(start, method)]
    return get


@pytest.fixture(scope="module")
def reference(cold_solves):
    """SLSQP on the whole problem, started 1e-3 off the cold solve from the nominal guess with
    ``auto``: the optimum that each parametrisation of test_cold_pendulum_matches_slsqp is
    compared with (about 5 s: run once, no longer once per parametrisation from its own
    solution; a solve that ended elsewhere is now measured against an independent start)."""
    prob, res = cold_solves("nominal", "auto")
    return slsqp(prob, np.array(res.us).ravel() + 1e-3, U_MAX)


@pytest.mark.parametrize("start,method", [("nominal", "auto"), ("nominal", "augmented_lagrangian"),
                                          ("rollout", "augmented_lagrangian")])
def test_cold_pendulum_matches_slsqp(start, method, cold_solves, reference):
    u_max = U_MAX
    prob, res = cold_solves(start, method)
    assert res.status == "converged", res.message
    assert res.al_phase is not None and res.al_phase["outer"] >= 1
    assert res.max_violation <= 1e-6 and res.max_gap < 1e-9
    us = np.array(res.us).ravel()
    om = np.array([x[1] for x in res.xs])
    assert np.isclose(np.abs(us).max(), u_max)  # torque limit active
    assert np.isclose(np.abs(om).max(), W_MAX, atol=1e-6)  # velocity limit active
    ref = reference
    # (with ftol 1e-16 SLSQP ends at the optimum with "positive directional derivative")
    assert ref.success or ref.status == 8, ref.message
    assert np.all(ref.x >= -u_max - 1e-9) and np.all(ref.x <= u_max + 1e-9)
    assert res.cost <= ref.fun + 1e-9
    assert abs(res.cost - ref.fun) <= 1e-6 * abs(ref.fun)
    # controls: SLSQP stops (status 8) up to 8e-4 N m away on the first knots, where the cost
    # is flat (measured; its cost is not lower than ours)
    assert np.max(np.abs(us - ref.x)) < 2e-3


def test_globalisation_setting_is_checked():
    s = ConstrainedSettings(verbose=False, globalisation="bogus")
    with pytest.raises(ValueError, match="globalisation"):
        ConstrainedFDDP(pendulum(5), s).solve(None, [np.zeros(1)] * 5)


def short_jump_description():
    """The vertical jump cut as in tests/test_reproducible.py ``short_jump``."""
    exp = yaml.safe_load((ROOT / "configs/experiments/jump_vertical.yaml").read_text())
    ground, flight, touchdown, _, standing = exp["phases"]
    exp["jump"]["height"] = 0.03
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                     dict(standing, duration=0.05)]
    robot = load_config(ROOT / "configs/robots/talos.yaml", "robot")
    return describe(robot, exp)


def test_cold_and_warm_start_reach_the_same_optimum_on_a_short_jump():
    desc = short_jump_description()
    cfg = dict(load_config(ROOT / "configs/solvers/constrained.yaml", "solver"), verbose=False)
    pen = dict(load_config(ROOT / "configs/solvers/penalty.yaml", "solver"), verbose=False)
    _, _, warm = solve_description(desc, dict(cfg, warm_start="penalty"), pen)
    _, _, cold = solve_description(desc, dict(cfg, warm_start="none"), pen)
    assert warm.status == cold.status == "converged", (warm.message, cold.message)
    assert warm.warm_start["solver"] == "penalty" and "al_phase" not in warm.warm_start
    assert cold.warm_start["solver"] == "none"
    assert cold.warm_start["initial_guess"] == pen["initial_guess"]
    assert cold.warm_start["al_phase"]["outer"] >= 1
    assert cold.max_violation <= 1e-6 and cold.max_gap < 1e-9
    assert abs(cold.cost - warm.cost) <= 1e-6 * abs(warm.cost)
