"""Independent physics check: a plan's Newton-Euler equations recomputed by MuJoCo."""
import json

import numpy as np
import pinocchio as pin
import pytest

from conftest import ROOT, write_short_jump
from wbto.pipeline import check, generate, solve
from wbto.robots import load_robot
from wbto.simulation import build_model
from wbto.simulation.physics_check import newton_euler_residual

CFG = ROOT / "configs"


@pytest.fixture(scope="module")
def talos_mj(talos):
    """Talos (the conftest reduction) and its MuJoCo model."""
    return talos, build_model(talos, {"meshes": False})


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    """A short Talos vertical jump (0.15 s ground, 3 cm flight, touchdown impulse, 0.05 s
    recovery; about 1 s to solve), saved by the pipeline stages; the robot as the solve stage
    loaded it (from the problem description)."""
    out = tmp_path_factory.mktemp("plan")
    exp, solvers = write_short_jump(out, modes=("penalty",))
    generate.run(CFG / "config.yaml", CFG / "robots/talos.yaml", exp, out / "problem.json")
    meta = solve.run(out / "problem.json", solvers["penalty"], out / "sol.npz",
                     out / "sol.json")
    assert meta["max_dynamics_gap"] < 1e-9  # the saved states are a rollout of the plan
    desc = json.loads((out / "problem.json").read_text())
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    return robot, build_model(robot, {"meshes": False}), dict(np.load(out / "sol.npz")), out


def perturbed(arrays, key, k, factor=None, add=None):
    out = {name: np.array(value) for name, value in arrays.items()}
    out[key][k] = out[key][k] * factor if factor is not None else out[key][k] + add
    return out


def test_solved_plan_passes(plan):
    robot, mj, arrays, _ = plan
    res = newton_euler_residual(robot, arrays, mj=mj)
    assert res["passed"]
    assert res["running_knots"] > 30 and res["impulse_knots"] >= 1
    assert res["base_residual_relative"] < 1e-8
    assert res["impulse_base_relative"] < 1e-8
    assert res["joint_residual_max_Nm"] < 1e-6  # armature and torques match MuJoCo's model
    assert res["impulse_joint_max_Nms"] < 1e-8
    assert abs(res["weight_N"] - robot.mass * 9.81) < 1e-6 * res["weight_N"]
    assert len(res["per_knot_relative"]) == len(arrays["us"])
    assert res["wrench_without_contact_knots"] == [] and res["nonfinite_knots"] == []
    json.dumps(res, allow_nan=False)


def test_scaled_wrench_fails_at_its_knot(plan):
    robot, mj, arrays, _ = plan
    kinds = arrays["knot_kind"]
    k = int(np.flatnonzero((kinds == "contact") & arrays["in_contact_left"])[5])
    res = newton_euler_residual(robot, perturbed(arrays, "wrench_left", k, factor=1.05), mj=mj)
    assert not res["passed"]
    assert res["worst_knot"] == k and res["base_worst_knot"] == k
    # the base force rows see 5 % of the left sole force
    assert res["base_force_max_N"] == pytest.approx(
        0.05 * np.linalg.norm(arrays["wrench_left"][k, :3]), rel=0.05)
    assert res["impulse_base_relative"] < 1e-8


def test_scaled_impulse_fails_at_its_knot(plan):
    robot, mj, arrays, _ = plan
    k = int(np.flatnonzero(arrays["knot_kind"] == "impulse")[0])
    side = "left" if arrays["in_contact_left"][k] else "right"
    res = newton_euler_residual(robot, perturbed(arrays, f"wrench_{side}", k, factor=1.05),
                                mj=mj)
    assert not res["passed"]
    assert res["worst_knot"] == k and res["impulse_worst_knot"] == k
    assert res["base_residual_relative"] < 1e-8


def test_dropped_support_fails(plan):
    robot, mj, arrays, _ = plan
    dropped = perturbed(arrays, "wrench_left", 0, factor=0.0)
    dropped["wrench_right"][0] = 0.0
    res = newton_euler_residual(robot, dropped, mj=mj)
    assert not res["passed"] and res["worst_knot"] == 0
    # the soles carry most of the weight at the first knot (the robot starts to crouch)
    assert res["base_force_max_N"] > 0.5 * res["weight_N"]


def test_nonfinite_state_fails_and_stays_json(plan):
    robot, mj, arrays, _ = plan
    res = newton_euler_residual(robot, perturbed(arrays, "xs", 7, add=np.nan), mj=mj)
    assert not res["passed"] and res["nonfinite_knots"] == [6, 7]
    json.dumps(res, allow_nan=False)


def test_torque_error_shows_on_joint_rows_only(plan):
    """Torques do not enter the base rows: a torque error is reported on the joint rows."""
    robot, mj, arrays, _ = plan
    res = newton_euler_residual(robot, perturbed(arrays, "us", 5, add=np.full(robot.nu, 3.0)),
                                mj=mj)
    assert res["passed"] and res["base_residual_relative"] < 1e-8
    assert res["joint_residual_max_Nm"] == pytest.approx(3.0, rel=1e-6)
    assert res["joint_worst_knot"] == 5


def falling_plan(robot, q, v, a, dt=0.01):
    nq = robot.model.nq
    v1 = v + a * dt
    x0, x1 = np.concatenate([q, v]), np.concatenate([pin.integrate(robot.model, q, v1 * dt), v1])
    return {"t": np.array([0.0, dt]), "xs": np.array([x0, x1]), "us": np.zeros((1, robot.nu)),
            "knot_kind": np.array(["contact"]), "wrench_left": np.zeros((1, 6)),
            "wrench_right": np.zeros((1, 6)), "in_contact_left": np.zeros(1, bool),
            "in_contact_right": np.zeros(1, bool)}, nq


def test_free_fall_at_rest_has_gravity_acceleration(talos_mj):
    """Pure MuJoCo: at rest, with no torque and no contact, every body falls with g, i.e. the
    base accelerates with R' g (local frame) and the joints do not accelerate."""
    robot, mj = talos_mj
    q = robot.q_nominal.copy()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)).coeffs()
    R = pin.Quaternion(q[3:7]).toRotationMatrix()
    a = np.zeros(robot.model.nv)
    a[:3] = R.T @ np.array([0.0, 0.0, -9.81])
    arrays, _ = falling_plan(robot, q, np.zeros(robot.model.nv), a)
    res = newton_euler_residual(robot, arrays, mj=mj)
    assert res["passed"] and res["base_residual_relative"] < 1e-12
    assert res["joint_residual_max_Nm"] < 1e-9
    a[:3] = np.array([0.0, 0.0, -9.81])  # world-frame acceleration read as local: wrong
    assert not newton_euler_residual(robot, falling_plan(robot, q, np.zeros(robot.model.nv), a)[0],
                                     mj=mj)["passed"]


def test_flying_robot_with_velocity_matches_pinocchio(talos_mj):
    """Fast base rotation and joint motion: Pinocchio's free-flight acceleration (aba, zero
    torque) satisfies MuJoCo's equations; this exercises the omega x v_lin term."""
    robot, mj = talos_mj
    rng = np.random.default_rng(3)
    q = robot.q_nominal.copy()
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.1, 0.4, -0.7)).coeffs()
    v = rng.normal(size=robot.model.nv) * 2.0
    a = pin.aba(robot.model, robot.model.createData(), q, v, np.zeros(robot.model.nv))
    arrays, _ = falling_plan(robot, q, v, a)
    res = newton_euler_residual(robot, arrays, mj=mj)
    assert res["base_residual_relative"] < 1e-9 and res["joint_residual_max_Nm"] < 1e-7
    # without the omega x v_lin term of d/dt (R v_lin) the base rows would be off by
    # m |omega x v_lin| (here tens of N)
    assert robot.mass * np.linalg.norm(np.cross(v[3:6], v[:3])) > 0.1 * res["weight_N"]


def test_stage_entry_writes_result(plan, tmp_path):
    robot, _, arrays, out = plan
    robot_cfg = CFG / "robots/talos.yaml"
    result = check.run(out / "sol.npz", out / "sol.json", robot_cfg, tmp_path / "ok.json")
    saved = json.loads((tmp_path / "ok.json").read_text())
    assert saved["passed"] and check.failure_message(saved) is None
    for key in ("versions", "git_revision", "config_sha256", "robot", "experiment", "solver",
                "base_residual_relative", "impulse_base_relative", "worst_knot"):
        assert key in saved
    assert saved["experiment"] == "jump_vertical" and saved["solver"] == "penalty"
    assert result["base_residual_max"] == saved["base_residual_max"]

    k = int(np.flatnonzero(arrays["in_contact_right"] & (arrays["knot_kind"] == "contact"))[3])
    bad = perturbed(arrays, "wrench_right", k, factor=1.05)
    np.savez(tmp_path / "bad.npz", **bad)
    failed = check.run(tmp_path / "bad.npz", out / "sol.json", robot_cfg, tmp_path / "bad.json")
    message = check.failure_message(failed)
    assert message and f"at knot {k} " in message and "\n" not in message
    assert not json.loads((tmp_path / "bad.json").read_text())["passed"]
