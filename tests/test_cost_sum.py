"""The structured cost accumulation (wbto.costs.sum.CostSum) against the readable reference.

Every knot (contact, flight, impulse, terminal) of a jump and of a walk with joint limits, in
both formulations (penalty: friction, CoP and limits as barrier costs; constrained: tracking
costs only), at the rollout of the initial guess and at a perturbed trajectory on which
barriers are active: cost values and all Gauss-Newton derivatives agree to round-off.
"""
import numpy as np
import pytest

from wbto.config import load_config
from wbto.costs.sum import CostSum, accumulate_reference
from wbto.pipeline.generate import describe
from wbto.problems import build_problem, initial_guess
from wbto.robots import load_robot

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def _problem(experiment, roles):
    desc = describe(load_config(ROOT / "configs" / "robots" / "talos.yaml", "robot"),
                    load_config(ROOT / "configs" / "experiments" / f"{experiment}.yaml",
                                "experiment"))
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    kw = {"roles": roles} if roles == ("cost", "penalty") else {
        "roles": ("cost",), "constraint_roles": ("penalty",)}
    problem = build_problem(desc, robot, **kw)
    return desc, problem


def _trajectories(desc, problem):
    xs, us = initial_guess(desc, problem, "nominal")
    rng = np.random.default_rng(0)
    nv = problem.state.ndx // 2
    pert = [problem.state.integrate(x, np.concatenate([0.05 * rng.standard_normal(nv),
                                                      0.5 * rng.standard_normal(nv)]))
            for x in xs]
    upert = [u + 5.0 * rng.standard_normal(u.shape) for u in us]
    return {"nominal": (xs, us), "perturbed": (pert, upert)}


def _compare(stage, data, kind, nu):
    ref = type("D", (), {})()
    ref.Lx, ref.Lxx = np.zeros_like(data.Lx), np.zeros_like(data.Lxx)
    ref.Lu, ref.Luu, ref.Lxu = (np.zeros_like(data.Lu), np.zeros_like(data.Luu),
                                np.zeros_like(data.Lxu))
    scale = stage.dt if kind == "contact" else 1.0
    accumulate_reference(stage.costs, data.ctx, ref, scale, with_u=bool(nu))
    for name in ("Lx", "Lxx") + (("Lu", "Luu", "Lxu") if nu else ()):
        a, b = getattr(data, name), getattr(ref, name)
        scale_ref = max(np.abs(b).max(), 1.0)
        assert np.abs(a - b).max() <= 1e-12 * scale_ref, (kind, name,
                                                          np.abs(a - b).max(), scale_ref)
    value = sum(c.value(data.ctx) for c in stage.costs)
    assert stage.cost_sum.value(data.ctx) == pytest.approx(value, rel=1e-13, abs=1e-12)


@pytest.mark.parametrize("experiment", ["jump_forward", "walk_dynamic"])
@pytest.mark.parametrize("roles", [("cost", "penalty"), ("cost",)])
def test_cost_sum_matches_reference_on_every_knot(experiment, roles):
    desc, problem = _problem(experiment, roles)
    groups = set()
    active_barriers = 0
    for xs, us in _trajectories(desc, problem).values():
        for k, stage in enumerate(problem.stages):
            data = stage.create_data()
            stage.calc(data, xs[k], us[k])
            stage.calc_diff(data, xs[k], us[k])
            _compare(stage, data, stage.kind, stage.nu)
            cs = stage.cost_sum
            groups |= {g for g in ("control", "state", "selection", "configuration", "generic")
                       if getattr(cs, g)} | ({"wrench"} if cs.wrench is not None else set())
            if cs.wrench is not None:
                active_barriers += int(np.count_nonzero(cs.wrench.excess(data.ctx.forces)
                                                        [~cs.wrench.quadratic]))
        term = problem.terminal
        data = term.create_data()
        term.calc(data, xs[-1])
        term.calc_diff(data, xs[-1])
        _compare(term, data, "terminal", 0)
    # every fast path was exercised, and barrier rows outside their interval (penalty)
    assert {"control", "state", "selection", "configuration"} <= groups
    if roles == ("cost", "penalty"):
        assert "wrench" in groups and active_barriers > 0


def test_state_difference_jacobian_is_identity_off_the_base():
    """The structure CostSum relies on: x1 ⊖ x0 has the Jacobian blockdiag(J6, I)."""
    desc, problem = _problem("jump_forward", ("cost",))
    state = problem.state
    assert state.euclidean_joints
    rng = np.random.default_rng(1)
    x0 = problem.x0
    x1 = state.integrate(x0, rng.standard_normal(state.ndx))
    J = state.jdifference_x1(x0, x1)
    J6 = state.jdifference_base(x0, x1)
    expected = np.eye(state.ndx)
    expected[:6, :6] = J6
    np.testing.assert_array_equal(J, expected)
    assert np.abs(J6 - np.eye(6)).max() > 1e-3   # a real rotation block


def test_wrench_cost_on_a_foot_not_in_contact_is_refused():
    from wbto.costs import Cost, WeightedQuadratic
    from wbto.residuals.contact_wrench import WrenchLinearResidual
    cost = Cost("wrench_left", WrenchLinearResidual(np.eye(6), 7, 4, 1, "rest_wrench"),
                WeightedQuadratic(np.ones(6)), 1.0)
    with pytest.raises(ValueError, match="wrench_left.*not a contact"):
        CostSum([cost], contact_frames=(9,))


def test_wrench_rows_keep_the_curvature_of_a_quadratic_at_zero():
    """A weighted-quadratic wrench row at r = 0 keeps its Hessian (the stacked form treats it as
    the interval [0, 0]); a barrier row inside its interval has none."""
    from types import SimpleNamespace
    from wbto.costs import Cost, QuadraticBarrier, WeightedQuadratic
    from wbto.residuals.base import KnotContext
    from wbto.residuals.contact_wrench import WrenchLinearResidual, friction_matrix
    ndx, nu = 4, 2
    rng = np.random.default_rng(2)
    rest = Cost("rest", WrenchLinearResidual(np.eye(6)[[0, 1]], 7, ndx, nu, "rest_wrench"),
                WeightedQuadratic([2.0, 3.0]), 0.5)
    fric = Cost("friction", WrenchLinearResidual(friction_matrix(0.5), 7, ndx, nu, "friction"),
                QuadraticBarrier([None] * 5, [0.0] * 5), 10.0)
    fric.activation.lower[:] = -np.inf
    ctx = KnotContext(None, None, np.zeros(ndx), np.zeros(nu), (7,),
                      forces=np.array([0.0, 0.0, 100.0, 0.0, 0.0, 0.0]),
                      df_dx=rng.standard_normal((6, ndx)), df_du=rng.standard_normal((6, nu)))
    fast = SimpleNamespace(Lx=np.zeros(ndx), Lxx=np.zeros((ndx, ndx)), Lu=np.zeros(nu),
                           Luu=np.zeros((nu, nu)), Lxu=np.zeros((ndx, nu)))
    CostSum([rest, fric], contact_frames=(7,)).accumulate(ctx, fast, 1.0)
    A = np.eye(6)[[0, 1]]
    expected = 0.5 * (A @ ctx.df_dx).T @ np.diag([2.0, 3.0]) @ (A @ ctx.df_dx)
    np.testing.assert_allclose(fast.Lxx, expected, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(fast.Lx, np.zeros(ndx), atol=0.0)
