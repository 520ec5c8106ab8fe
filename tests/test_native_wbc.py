"""The native wbc step (wbto._native.WbcStep, src/native/wbc.cpp) against the Python reference
(``backend: python``, WholeBodyQPController._python_step).

* One step at a time, from the same sequence of perturbed states in double support, single
  support (swing foot), flight (flight feet) and a planned contact whose sole is still above
  ``touchdown_height``: the torques agree to 1e-8 relative and the accelerations and wrenches
  with them. Both sides solve the same QP with the same ProxQP (0.8.0, dense, scalar code);
  their inputs differ only by rounding (Pinocchio's Python bindings vs our build of the same
  templates, numpy vs Eigen products), so the solutions differ by rounding amplified by the
  QP's conditioning (measured: 3e-14 relative at worst, the same ProxQP iteration counts), far
  inside ProxQP's own tolerance (eps_abs = 1e-8), which bounds how far two solves of the same
  QP may land apart.
* A whole short validation (the short Talos jump of tests/conftest.py, 1 s hold) with both
  backends: the same outcome (upright), the same QP statistics, and joint RMSE and base drift
  equal to 1e-6 (absolute). Measured: applied torques 8e-12 N m apart at worst, MuJoCo's joint
  positions 2e-15 rad; the loop is stable, so rounding stays rounding. 1e-6 is loose against
  that on purpose (another compiler or CPU may round differently), and still 1000x below the
  numbers compared (RMSE 5e-3 rad, drift 1e-3 m), where a real difference (e.g. a touchdown
  detected one step apart) is expected to show.
* ``backend: native`` without the compiled core fails naming the setting.
"""
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from conftest import ROOT, write_short_jump
from wbto import native
from wbto.pipeline import generate, solve
from wbto.pipeline.simulate import load_plan
from wbto.robots import load_robot
from wbto.simulation.interpolation import interpolate_plan
from wbto.simulation.run import simulate_plan
from wbto.simulation.wbc import WholeBodyQPController

CONFIGS = ROOT / "configs"
pytestmark = pytest.mark.skipif(not native.available(), reason="wbto._native is not built")


def load(path):
    return yaml.safe_load(Path(path).read_text())


def wbc_cfg(backend):
    return dict(load(CONFIGS / "controllers" / "wbc.yaml"), backend=backend)


@pytest.fixture(scope="module")
def robot():
    return load_robot(load(CONFIGS / "robots" / "talos.yaml"), "fixed_arms")


def stepping_plan(robot, knot_dt=0.01):
    """The nominal posture with the planned contacts: double support, right foot swing,
    flight, double support (10 knots each); wrenches half the weight per planned contact."""
    n = 40
    model, q = robot.model, robot.q_nominal
    weight = robot.mass * float(np.linalg.norm(model.gravity.linear))
    left = np.array([True] * 20 + [False] * 10 + [True] * 10)
    right = np.array([True] * 10 + [False] * 20 + [True] * 10)
    wrench = np.zeros((n, 6))
    wrench[:, 2] = weight / 2
    tau = pin.rnea(model, model.createData(), q, np.zeros(model.nv), np.zeros(model.nv))[6:]
    return {"t": np.arange(n + 1) * knot_dt, "xs": np.tile(robot.x_nominal, (n + 1, 1)),
            "us": np.tile(tau, (n, 1)), "knot_kind": np.array(["contact"] * n),
            "in_contact_left": left, "in_contact_right": right,
            "wrench_left": wrench * left[:, None], "wrench_right": wrench * right[:, None]}


def states(robot, rng, count):
    """Perturbed nominal states; the odd ones raised by 2 cm (planned contacts not touched
    down yet: the contact schedule's height test)."""
    for i in range(count):
        lift = 0.02 if i % 2 else -2e-3
        dq = np.concatenate([[0.0, 0.0, lift], 0.01 * rng.standard_normal(3),
                             0.02 * rng.standard_normal(robot.nu)])
        yield (pin.integrate(robot.model, robot.q_nominal, dq),
               0.2 * rng.standard_normal(robot.model.nv))


def test_one_step_agrees_with_the_python_step(robot):
    plan = stepping_plan(robot)
    ref = interpolate_plan(plan, dt=0.001, hold_s=0.0, accelerations="knots")
    ctrl = {b: WholeBodyQPController(robot, wbc_cfg(b), ref, plan) for b in ("python", "native")}
    assert ctrl["native"]._native is not None and ctrl["python"]._native is None
    rng = np.random.default_rng(0)
    contacts, worst = set(), 0.0
    # the same sequence on both (ProxQP keeps the preconditioner of its first solve per size)
    for k in (3, 50, 150, 250, 350, 5, 120, 220, 390, 15, 160, 260):
        for q, v in states(robot, rng, 2):
            tau = {b: np.array(c(k, q, v)) for b, c in ctrl.items()}
            last = {b: c.last for b, c in ctrl.items()}
            scale = np.abs(tau["python"]).max()
            err = np.abs(tau["native"] - tau["python"]).max() / scale
            worst = max(worst, err)
            assert err < 1e-8, (k, err)
            assert set(last["native"]["wrenches"]) == set(last["python"]["wrenches"])
            contacts.add(tuple(sorted(last["python"]["wrenches"])))
            np.testing.assert_allclose(last["native"]["a"], last["python"]["a"],
                                       rtol=0, atol=1e-8 * np.abs(last["python"]["a"]).max())
            for side, w in last["python"]["wrenches"].items():
                np.testing.assert_allclose(last["native"]["wrenches"][side], w, rtol=0,
                                           atol=1e-8 * np.abs(w).max())
    # double support, each single support (swing task), flight (flight task) were all solved
    assert contacts == {("left", "right"), ("left",), ()}, contacts
    summaries = {b: c.gains_summary() for b, c in ctrl.items()}
    for key in ("qp_steps", "qp_failures", "max_qp_iterations"):
        assert summaries["native"][key] == summaries["python"][key]
    assert summaries["native"]["backend"] == "native"
    print(f"worst relative torque difference {worst:.2e}")


@pytest.fixture(scope="module")
def short_jump(tmp_path_factory):
    folder = tmp_path_factory.mktemp("native_wbc_jump")
    exp, solvers = write_short_jump(folder, modes=("penalty",))
    generate.run(CONFIGS / "config.yaml", CONFIGS / "robots/talos.yaml", exp,
                 folder / "problem.json")
    solve.run(folder / "problem.json", solvers["penalty"], folder / "penalty.npz",
              folder / "penalty.json")
    meta = json.loads((folder / "penalty.json").read_text())
    talos = load_robot(load(CONFIGS / "robots" / "talos.yaml"), meta["robot"]["reduction"])
    return talos, load_plan(folder / "penalty.npz")


def test_short_validation_same_outcome_with_both_backends(short_jump):
    talos, plan = short_jump
    sim = dict(load(CONFIGS / "simulation.yaml"), meshes=False, hold_s=1.0, progress_interval=0)
    out = {b: simulate_plan(talos, plan, wbc_cfg(b), sim) for b in ("python", "native")}
    (a_py, s_py), (a_nat, s_nat) = out["python"], out["native"]
    assert s_py["upright"] and s_nat["upright"]
    assert s_nat["fallen_at_s"] == s_py["fallen_at_s"]
    for key in ("qp_steps", "qp_failures"):
        assert s_nat["gains"][key] == s_py["gains"][key]
    assert s_nat["joint_rmse"]["plan"] == pytest.approx(s_py["joint_rmse"]["plan"], abs=1e-6)
    assert s_nat["joint_rmse"]["overall"] == pytest.approx(s_py["joint_rmse"]["overall"],
                                                           abs=1e-6)
    assert s_nat["final_base_drift_m"] == pytest.approx(s_py["final_base_drift_m"], abs=1e-6)
    assert s_nat["max_base_deviation"] == pytest.approx(s_py["max_base_deviation"], abs=1e-6)
    diff = np.abs(a_nat["tau"] - a_py["tau"]).max()
    print(f"largest applied torque difference {diff:.2e} N m, q_sim "
          f"{np.abs(a_nat['q_sim'] - a_py['q_sim']).max():.2e} rad; controller "
          f"{s_py['controller_us_per_step']:.0f} us (python) vs "
          f"{s_nat['controller_us_per_step']:.0f} us (native) per step")


def test_native_backend_without_the_core_names_the_setting(robot, monkeypatch):
    plan = stepping_plan(robot)
    ref = interpolate_plan(plan, dt=0.001, hold_s=0.0, accelerations="knots")

    def unavailable():
        raise native.NativeUnavailable("the compiled core wbto._native is not built (test)")

    monkeypatch.setattr(native, "load", unavailable)
    with pytest.raises(native.NativeUnavailable, match="backend: native"):
        WholeBodyQPController(robot, wbc_cfg("native"), ref, plan)
    WholeBodyQPController(robot, wbc_cfg("python"), ref, plan)  # the reference needs no core
    with pytest.raises(ValueError, match="backend 'fortran'"):
        WholeBodyQPController(robot, wbc_cfg("fortran"), ref, plan)
