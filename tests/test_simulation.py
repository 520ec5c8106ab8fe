"""Short real MuJoCo simulations: standing Talos with PD + static feed-forward torques."""
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from wbto.pipeline import simulate as simulate_stage
from wbto.robots import load_robot
from wbto.simulation.run import simulate_plan

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def load(path):
    return yaml.safe_load(Path(path).read_text())


@pytest.fixture(scope="module")
def talos():
    return load_robot(load(CONFIGS / "robots" / "talos.yaml"), "fixed_arms")


def static_torques(robot):
    """Joint torques holding the nominal posture, the gravity load split over both soles
    (least-norm contact wrenches f with J_base^T f = g_base)."""
    model, data, q = robot.model, robot.model.createData(), robot.q_nominal
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    jac = np.vstack([pin.getFrameJacobian(model, data, foot.frame_id, pin.LOCAL_WORLD_ALIGNED)
                     for foot in robot.feet.values()])
    wrenches = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
    return g[6:] - jac[:, 6:].T @ wrenches


def standing_plan(robot, duration, knot_dt=0.01, gains=None):
    n = int(round(duration / knot_dt))
    plan = {"t": np.arange(n + 1) * knot_dt, "xs": np.tile(robot.x_nominal, (n + 1, 1)),
            "us": np.tile(static_torques(robot), (n, 1)), "knot_kind": np.array(["contact"] * n)}
    if gains is not None:
        plan["K"] = np.tile(gains, (n, 1, 1))
    return plan


def test_standing_pd_holds_posture_and_weight(talos):
    sim_cfg = load(CONFIGS / "simulation.yaml")
    sim_cfg["hold_s"] = 0.0
    arrays, summary = simulate_plan(talos, standing_plan(talos, 0.5),
                                    load(CONFIGS / "controllers" / "pd.yaml"), sim_cfg)
    m = len(arrays["t"])
    assert m == 501 and np.allclose(np.diff(arrays["t"]), 0.001)
    for key in ("q_ref", "q_sim", "v_ref", "v_sim", "tau"):
        assert arrays[key].shape == (m, talos.nu)
    for key in ("base_ref", "base_sim", "base_deviation"):
        assert arrays[key].shape == (m, 3)
    assert summary["upright"] and summary["fallen_at_s"] is None
    assert summary["hold_s"] == 0.0 and summary["duration_s"] == pytest.approx(0.501)
    assert summary["joint_rmse"]["overall"] < 0.01
    assert summary["max_base_deviation"] < 0.02
    assert summary["real_time_factor"] > 0
    # summed vertical floor force on the soles = weight (after the initial settling)
    weight = talos.mass * float(-talos.model.gravity.linear[2])
    fz = arrays["contact_force_left"][:, 2] + arrays["contact_force_right"][:, 2]
    last = arrays["t"] >= 0.4
    assert abs(fz[last].mean() - weight) < 0.02 * weight
    assert np.all(np.abs(fz[last] - weight) < 0.05 * weight)
    # the recorded torques are MuJoCo's applied actuator forces, within the limits
    assert np.all(np.abs(arrays["tau"]) <= talos.torque_limits + 1e-9)
    np.testing.assert_allclose(arrays["tau"][-1], static_torques(talos), atol=0.05 * weight)


def test_pipeline_stage_with_feedback_gains(talos, tmp_path):
    """pipeline.simulate.run on a saved plan whose gains K are a joint PD written as
    u = us + K (x ⊖ xs): the robot stays up and the outputs follow docs/data-format.md."""
    nv, nu = talos.model.nv, talos.nu
    gains = np.zeros((nu, 2 * nv))
    gains[:, 6:nv] = -600.0 * np.eye(nu)
    gains[:, nv + 6:] = -12.0 * np.eye(nu)
    plan = standing_plan(talos, 0.2, gains=gains)
    npz, meta = tmp_path / "plan.npz", tmp_path / "plan.json"
    np.savez(npz, **plan)
    meta.write_text(json.dumps({"robot": {"name": "talos", "reduction": "fixed_arms"},
                                "experiment": "standing", "solver": "none",
                                "status": "max_iterations", "config_sha256": "abc"}))
    sim_cfg = load(CONFIGS / "simulation.yaml")
    sim_cfg.update(hold_s=0.1, meshes=False)
    sim_path = tmp_path / "simulation.yaml"
    sim_path.write_text(yaml.safe_dump(sim_cfg))
    out_npz, out_json = tmp_path / "out" / "feedback.npz", tmp_path / "out" / "feedback.json"
    simulate_stage.run(npz, meta, CONFIGS / "robots" / "talos.yaml",
                       CONFIGS / "controllers" / "feedback.yaml", out_npz, out_json,
                       sim_cfg_path=sim_path, timing_json=tmp_path / "timing.json")
    result = json.loads(out_json.read_text())
    # run times live in their own file, not in the (byte-reproducible) result
    assert not {"real_time_factor", "wall_time_s", "controller_us_per_step"} & set(result)
    assert json.loads((tmp_path / "timing.json").read_text())["real_time_factor"] > 0
    assert result["plan_status"] == "max_iterations"
    assert result["plan_config_sha256"] == "abc"
    assert result["controller"] == "feedback" and result["upright"]
    for key in ("joint_rmse", "max_base_deviation", "final_base_drift_m", "final_tilt_deg",
                "fallen_at_s", "hold_s", "damping", "flight_torque_sign_flips",
                "sim_dt", "gains", "versions", "git_revision",
                "config_sha256"):
        assert key in result
    assert set(result["joint_rmse"]["per_joint"]) == set(talos.actuated_joints)
    assert result["joint_rmse"]["overall"] < 0.01
    assert result["hold_s"] == 0.1 and result["damping"] == "implicit"
    assert result["final_base_drift_m"] < 0.02 and result["final_tilt_deg"] < 2.0
    with np.load(out_npz) as arrays:
        assert arrays["t"].shape == (301,)
        assert arrays["q_sim"].shape == (301, nu)
        np.testing.assert_allclose(arrays["base_deviation"],
                                   arrays["base_sim"] - arrays["base_ref"])
    assert not list((tmp_path / "out").glob(".*.tmp"))


def test_pchip_controls_do_not_overshoot_a_torque_jump_between_short_knots():
    """A take-off resolved in 1 ms knots: the torque ramps to its limit and jumps back (the
    executable jumps' knee, -325 -> +54 N m). The cubic spline through the knots overshoots the
    limit between them, the shape-preserving cubic (the default, configs/simulation.yaml) stays
    within the knot values, and both pass through every knot value."""
    from wbto.simulation.interpolation import _interpolate_controls

    times = np.concatenate([np.arange(0.0, 0.40, 0.01), 0.40 + 0.001 * np.arange(31),
                            0.431 + 0.01 * np.arange(1, 10)])
    u = np.where(times < 0.4295, -325.0 * np.minimum(1.0, times / 0.4), 54.0)[:, None]
    query = np.arange(0.0, times[-1], 1e-4)
    for method in ("cubic", "pchip"):
        at_knots = _interpolate_controls(times, u, times, method)
        assert np.allclose(at_knots, u), method
    cubic = _interpolate_controls(times, u, query, "cubic")
    pchip = _interpolate_controls(times, u, query, "pchip")
    assert cubic.min() < -330.0 or cubic.max() > 60.0  # the spline rings at the jump
    assert -325.0 - 1e-9 <= pchip.min() and pchip.max() <= 54.0 + 1e-9
