"""Every residual, activation and stage of the jump problem: derivatives against finite
differences at random states."""
import copy

import numpy as np
import pytest

from wbto.costs import QuadraticBarrier, WeightedQuadratic
from wbto.problems import build_jump, build_problem

EPS = 1e-7


@pytest.fixture(scope="module")
def problem(talos, jump_cfg):
    # with the apex rows (frame translation residuals in flight), weighted in mode penalty
    cfg = copy.deepcopy(jump_cfg)
    cfg["jump"]["apex_bounds"] = [0.8, 1.2]
    cfg["weights"]["apex_penalty"] = 1.0e3
    desc = build_jump(talos, cfg)
    return desc, build_problem(desc, talos)


def knot_index(desc, kind, contacts, phase=None):
    return next(i for i, k in enumerate(desc["knots"])
                if k["kind"] == kind and len(k["contacts"]) == contacts
                and phase in (None, k["phase"]))


def random_point(problem, stage, seed):
    rng = np.random.default_rng(seed)
    x = problem.state.integrate(problem.x0, 0.05 * rng.standard_normal(problem.state.ndx))
    u = 5.0 * rng.standard_normal(stage.nu)
    return x, u


def rel_err(A, B):
    return np.abs(A - B).max() / max(np.abs(B).max(), 1.0)


# first knot of: support, flight, touchdown, standing (CoM, feet, joint posture, rest terms)
CASES = [("contact", 2, None), ("contact", 0, None), ("impulse", 2, None),
         ("contact", 2, "standing")]


@pytest.mark.parametrize("kind,contacts,phase", CASES)
def test_residual_jacobians(problem, kind, contacts, phase):
    desc, prob = problem
    stage = prob.stages[knot_index(desc, kind, contacts, phase)]
    x, u = random_point(prob, stage, 0)
    data = stage.create_data()
    stage.calc(data, x, u)
    stage.calc_diff(data, x, u)
    assert stage.costs, "the knot has terms"
    for cost in stage.costs:
        r0 = cost.residual.calc(data.ctx).copy()
        Rx, Ru = cost.residual.calc_diff(data.ctx)
        Rx_fd = np.zeros_like(Rx)
        for i in range(prob.state.ndx):
            e = np.zeros(prob.state.ndx)
            e[i] = EPS
            d2 = stage.create_data()
            stage.calc(d2, prob.state.integrate(x, e), u)
            Rx_fd[:, i] = (cost.residual.calc(d2.ctx) - r0) / EPS
        assert rel_err(Rx, Rx_fd) < 1e-5, cost.name
        if stage.nu:
            Ru_fd = np.zeros_like(Ru)
            for i in range(stage.nu):
                e = np.zeros(stage.nu)
                e[i] = EPS
                d2 = stage.create_data()
                stage.calc(d2, x, u + e)
                Ru_fd[:, i] = (cost.residual.calc(d2.ctx) - r0) / EPS
            assert rel_err(Ru, Ru_fd) < 1e-5, cost.name


@pytest.mark.parametrize("activation", [
    WeightedQuadratic([1.0, 2.0, 3.0, 0.5]),
    QuadraticBarrier([-1.0, -np.inf, 0.0, -0.5], [1.0, 0.2, np.inf, 0.5], [1.0, 2.0, 3.0, 4.0]),
])
def test_activation_gradients(activation):
    rng = np.random.default_rng(1)
    for _ in range(5):
        r = 2.0 * rng.standard_normal(4)
        g, h = activation.gradient_hessian(r)
        g_fd = np.array([(activation.value(r + EPS * e) - activation.value(r - EPS * e)) / (2 * EPS)
                         for e in np.eye(4)])
        assert np.allclose(g, g_fd, atol=1e-6)
        h_fd = np.array([(activation.gradient_hessian(r + EPS * e)[0][i]
                          - activation.gradient_hessian(r - EPS * e)[0][i]) / (2 * EPS)
                         for i, e in enumerate(np.eye(4))])
        assert np.allclose(h, h_fd, atol=1e-5)


def test_barrier_is_zero_inside_and_quadratic_outside():
    act = QuadraticBarrier([-1.0], [1.0], [2.0])
    assert act.value(np.array([0.3])) == 0.0
    assert act.value(np.array([1.5])) == pytest.approx(0.5 * 2.0 * 0.25)
    assert act.value(np.array([-2.0])) == pytest.approx(0.5 * 2.0 * 1.0)


@pytest.mark.parametrize("kind,contacts,phase", CASES)
def test_stage_derivatives(problem, kind, contacts, phase):
    """Dynamics Fx, Fu and the summed cost gradient Lx, Lu of a whole knot."""
    desc, prob = problem
    stage = prob.stages[knot_index(desc, kind, contacts, phase)]
    state = prob.state
    x, u = random_point(prob, stage, 2)
    x[state.nq:] = 0.0  # inside the friction/CoP sets: no barrier kink under the perturbation
    d = stage.create_data()
    stage.calc(d, x, u)
    stage.calc_diff(d, x, u)
    Fx, Lx = np.zeros_like(d.Fx), np.zeros(state.ndx)
    for i in range(state.ndx):
        e = np.zeros(state.ndx)
        e[i] = EPS
        d2 = stage.create_data()
        stage.calc(d2, state.integrate(x, e), u)
        Fx[:, i] = state.difference(d.xnext, d2.xnext) / EPS
        d3 = stage.create_data()
        stage.calc(d3, state.integrate(x, -e), u)
        Lx[i] = (d2.cost - d3.cost) / (2 * EPS)
    assert rel_err(d.Fx, Fx) < 1e-5
    assert rel_err(d.Lx, Lx) < 1e-4
    if stage.nu:
        Fu, Lu = np.zeros_like(d.Fu), np.zeros(stage.nu)
        for i in range(stage.nu):
            e = np.zeros(stage.nu)
            e[i] = EPS
            d2, d3 = stage.create_data(), stage.create_data()
            stage.calc(d2, x, u + e)
            stage.calc(d3, x, u - e)
            Fu[:, i] = state.difference(d.xnext, d2.xnext) / EPS
            Lu[i] = (d2.cost - d3.cost) / (2 * EPS)
        assert rel_err(d.Fu, Fu) < 1e-5
        assert rel_err(d.Lu, Lu) < 1e-4


def test_terminal_derivatives(problem):
    _, prob = problem
    T, state = prob.terminal, prob.state
    x = state.integrate(prob.x0, 0.05 * np.random.default_rng(3).standard_normal(state.ndx))
    d = T.create_data()
    T.calc(d, x)
    T.calc_diff(d, x)
    Lx = np.zeros(state.ndx)
    for i in range(state.ndx):
        e = np.zeros(state.ndx)
        e[i] = EPS
        d2, d3 = T.create_data(), T.create_data()
        T.calc(d2, state.integrate(x, e))
        T.calc(d3, state.integrate(x, -e))
        Lx[i] = (d2.cost - d3.cost) / (2 * EPS)
    assert rel_err(d.Lx, Lx) < 1e-5
