"""Mode ``constrained`` on the forward jump: hard friction/CoP constraints hold on the saved
data, gaps are closed, and the constraint rows' derivatives match finite differences."""
import json

import numpy as np
import pytest
import yaml

from conftest import ROOT
from wbto.pipeline import generate, solve
from wbto.problems import build_jump, build_problem
from wbto.robots import is_available

EPS = 1e-7
TOL = 1e-4  # N, N m, rad, rad/s


def run_modes(tmp, robot):
    cfg = ROOT / "configs"
    generate.run(cfg / "config.yaml", cfg / f"robots/{robot}.yaml",
                 cfg / "experiments/jump_forward.yaml", tmp / "problem.json")
    metas = {}
    for mode in ("penalty", "constrained"):  # constrained starts from the saved penalty plan
        solve.run(tmp / "problem.json", cfg / f"solvers/{mode}.yaml", tmp / f"{mode}.npz",
                  tmp / f"{mode}.json",
                  warm_start_solution=(tmp / "penalty.npz", tmp / "penalty.json"))
        metas[mode] = json.loads((tmp / f"{mode}.json").read_text())
    return metas


def rh5_available():
    return is_available(yaml.safe_load((ROOT / "configs/robots/rh5.yaml").read_text()))


@pytest.mark.parametrize("robot", [
    "talos",
    pytest.param("rh5", marks=pytest.mark.skipif(not rh5_available(),
                                                  reason="RH5 URDF not found (WBTO_RH5_DIR)"))])
def test_forward_jump_both_modes(tmp_path, robot):
    metas = run_modes(tmp_path, robot)
    c = metas["constrained"]
    assert metas["penalty"]["status"] == "converged"
    assert c["status"] == "converged", c["stop_criterion"]
    assert c["max_dynamics_gap"] <= 1e-8
    for kind in ("torque", "friction", "cop"):
        assert c["max_violation"][kind] <= TOL, kind
    for kind, value in c["constraint_violation_per_kind"].items():
        assert value <= TOL, kind
    assert c["qp_iterations"] > 0 and c["warm_start"]["status"] == "converged"
    assert c["warm_start"]["from_file"]
    assert c["warm_start"]["iterations"] == metas["penalty"]["iterations"]
    assert np.isfinite(c["dual_infeasibility"])
    # the hard constraints are not looser than the penalties
    assert c["max_violation"]["cop"] <= metas["penalty"]["max_violation"]["cop"] + 1e-9
    # touchdown equalities: the soles land on the ground at the planned placement (issue 6)
    (touch,) = c["touchdown"]
    for foot in ("left", "right"):
        assert abs(touch["feet"][foot]["height_m"]) <= 1e-4
        assert touch["feet"][foot]["placement_error_m"] <= 1e-3
        assert touch["feet"][foot]["orientation_error_rad"] <= 1e-3
    assert abs(c["jump"]["landing_error_m"]) <= 1e-3
    # terminal rest equality: the plan ends standing, CoP in the inner half of each sole
    # (the legs still turn the soles back to their references by the Baumgarte position gain:
    # measured 1.05e-3 rad/s on Talos at the last knot, within the band of terminal_leg_speed)
    assert c["final_state"]["max_abs_velocity"] <= 2e-3
    assert c["final_state"]["cop_in_inner_half"]
    for meta in metas.values():
        assert meta["physics_check"]["passed"], meta["physics_check"]


def test_constraint_rows_derivatives(talos):
    cfg = yaml.safe_load((ROOT / "configs/experiments/jump_forward.yaml").read_text())
    desc = build_jump(talos, cfg)
    prob = build_problem(desc, talos, roles=("cost",), constraint_roles=("penalty",))
    state = prob.state
    rng = np.random.default_rng(5)
    kinds_seen = set()
    for stage in prob.stages:
        if not stage.nc or stage.kind in kinds_seen:
            continue
        kinds_seen.add(stage.kind)
        x = state.integrate(prob.x0, 0.05 * rng.standard_normal(state.ndx))
        u = 5.0 * rng.standard_normal(stage.nu)
        d = stage.create_data()
        stage.calc(d, x, u)
        stage.calc_diff(d, x, u)
        Gx = np.zeros_like(d.Gx)
        for i in range(state.ndx):
            e = np.zeros(state.ndx)
            e[i] = EPS
            d2 = stage.create_data()
            stage.calc(d2, state.integrate(x, e), u)
            Gx[:, i] = (d2.g - d.g) / EPS
        assert np.abs(Gx - d.Gx).max() / max(np.abs(Gx).max(), 1.0) < 1e-5
        for i in range(stage.nu):
            e = np.zeros(stage.nu)
            e[i] = EPS
            d2 = stage.create_data()
            stage.calc(d2, x, u + e)
            assert np.allclose((d2.g - d.g) / EPS, d.Gu[:, i], rtol=1e-4, atol=1e-4)
        expected = {"friction", "cop", "yaw", "joint_position"} | (
            {"touchdown"} if stage.kind == "impulse" else set())
        assert set(stage.g_kinds) == expected
    assert kinds_seen == {"contact", "impulse"}


def test_joint_bound_residuals(talos):
    from wbto.dynamics import MultibodyState
    from wbto.residuals import JointPositionResidual, JointVelocityResidual, KnotContext
    model = talos.model
    state = MultibodyState(model)
    x = state.integrate(talos.x_nominal, 0.1 * np.random.default_rng(0).standard_normal(state.ndx))
    for res in (JointPositionResidual(model.nq, model.nv), JointVelocityResidual(model.nq, model.nv)):
        ctx = KnotContext(model, model.createData(), x, np.zeros(talos.nu))
        r0 = res.calc(ctx).copy()
        Rx, Ru = res.calc_diff(ctx)
        for i in range(state.ndx):
            e = np.zeros(state.ndx)
            e[i] = EPS
            ctx2 = KnotContext(model, model.createData(), state.integrate(x, e), np.zeros(talos.nu))
            assert np.allclose((res.calc(ctx2) - r0) / EPS, Rx[:, i], atol=1e-6)
        assert not Ru.any()


def test_terminal_rest_rows(talos):
    """The terminal rest equality: base velocity and the velocities of the joints off the
    support legs (14 rows on Talos with free arms), and the band on the legs' 12 joint speeds
    (``terminal_leg_speed``); Jacobian vs finite differences. (The thesis's formulation: the
    default's terminal knot has the joint position range as well.)"""
    from wbto.config import load_config
    cfg = load_config(ROOT / "configs/experiments/jump_forward_thesis.yaml", "experiment")
    speed = cfg["terminal_leg_speed"]
    without = dict(cfg)
    del without["terminal_leg_speed"]
    term = build_problem(build_jump(talos, without), talos, roles=("cost",),
                         constraint_roles=("penalty",)).terminal
    assert term.nc == talos.model.nv - 12 and set(term.g_kinds) == {"rest"}
    assert np.all(term.g_lower == 0.0) and np.all(term.g_upper == 0.0)
    desc = build_jump(talos, cfg)
    prob = build_problem(desc, talos, roles=("cost",), constraint_roles=("penalty",))
    term, state = prob.terminal, prob.state
    assert term.nc == talos.model.nv and set(term.g_kinds) == {"rest"}
    assert np.count_nonzero(term.g_lower == -speed) == 12
    assert np.count_nonzero(term.g_upper == speed) == 12
    assert np.count_nonzero((term.g_lower == 0.0) & (term.g_upper == 0.0)) == talos.model.nv - 12
    rng = np.random.default_rng(3)
    x = state.integrate(prob.x0, 0.1 * rng.standard_normal(state.ndx))
    d = term.create_data()
    term.calc(d, x)
    term.calc_diff(d, x)
    Gx = np.zeros_like(d.Gx)
    for i in range(state.ndx):
        e = np.zeros(state.ndx)
        e[i] = EPS
        d2 = term.create_data()
        term.calc(d2, state.integrate(x, e))
        Gx[:, i] = (d2.g - d.g) / EPS
    assert np.abs(Gx - d.Gx).max() < 1e-5
