"""The whole-body QP stabilizer (controller kind ``wbc``, wbto.simulation.wbc) in MuJoCo.

* One QP step is checked against Pinocchio's RNEA: the torques and sole wrenches it returns
  satisfy the full rigid-body dynamics with its accelerations, and the wrenches lie in the
  friction pyramid with the CoP inside the sole.
* Standing Talos: upright with millimetre drift; under a lateral push of 0.1 x its weight for
  0.1 s in the hold it stays up, and a push of 1.5 x its weight knocks it over (the fall
  detector must fire).
* A short jump solved by the pipeline: upright, and its base deviation smaller than the PD's.
"""
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from conftest import ROOT, write_short_jump
from wbto.pipeline import generate, simulate, solve
from wbto.robots import load_robot
from wbto.simulation.interpolation import interpolate_plan
from wbto.simulation.push import largest_push
from wbto.simulation.run import push_window, simulate_plan
from wbto.simulation.wbc import WholeBodyQPController

CONFIGS = ROOT / "configs"


def load(path):
    return yaml.safe_load(Path(path).read_text())


@pytest.fixture(scope="module")
def robot():
    return load_robot(load(CONFIGS / "robots" / "talos.yaml"), "fixed_arms")


def sim_cfg(hold_s):
    cfg = load(CONFIGS / "simulation.yaml")
    cfg.update(meshes=False, hold_s=hold_s, progress_interval=0)
    return cfg


def standing_plan(robot, duration=0.1, knot_dt=0.01):
    """The nominal posture held, the weight split evenly over the soles (wrenches in the plan
    format of docs/data-format.md; torques from RNEA with those wrenches)."""
    n = int(round(duration / knot_dt))
    model, data, q = robot.model, robot.model.createData(), robot.q_nominal
    pin.framesForwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    weight = robot.mass * float(np.linalg.norm(model.gravity.linear))
    wrench = np.zeros(6)
    wrench[2] = weight / 2
    tau = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
    for foot in robot.feet.values():
        tau = tau - pin.getFrameJacobian(model, data, foot.frame_id, pin.LOCAL).T @ wrench
    return {"t": np.arange(n + 1) * knot_dt, "xs": np.tile(robot.x_nominal, (n + 1, 1)),
            "us": np.tile(tau[6:], (n, 1)), "knot_kind": np.array(["contact"] * n),
            "in_contact_left": np.ones(n, bool), "in_contact_right": np.ones(n, bool),
            "wrench_left": np.tile(wrench, (n, 1)), "wrench_right": np.tile(wrench, (n, 1))}


def test_one_step_satisfies_the_dynamics_and_the_contact_sets(robot):
    cfg = load(CONFIGS / "controllers" / "wbc.yaml")
    plan = standing_plan(robot)
    ref = interpolate_plan(plan, dt=0.001, hold_s=0.0, accelerations="knots")
    ctrl = WholeBodyQPController(robot, cfg, ref, plan)
    rng = np.random.default_rng(0)
    q = pin.integrate(robot.model, robot.q_nominal,
                      np.concatenate([[0.0, 0.0, -2e-3], 0.005 * rng.standard_normal(3),
                                      0.01 * rng.standard_normal(robot.nu)]))
    v = 0.1 * rng.standard_normal(robot.model.nv)
    tau = ctrl(3, q, v)
    assert ctrl.qp_failures == 0 and set(ctrl.last["wrenches"]) == {"left", "right"}
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    generalized = pin.rnea(model, data, q, v, ctrl.last["a"])
    for side, wrench in ctrl.last["wrenches"].items():
        jac = pin.getFrameJacobian(model, data, robot.feet[side].frame_id, pin.LOCAL)
        generalized = generalized - jac.T @ wrench
    np.testing.assert_allclose(generalized[:6], 0.0, atol=1e-6 * robot.mass * 9.81)
    np.testing.assert_allclose(generalized[6:], tau, atol=1e-6)
    assert np.all(np.abs(tau) <= robot.torque_limits * (1 + 1e-9))
    mu = cfg["friction_margin"] * robot.friction_coefficient / np.sqrt(2)
    for side, (fx, fy, fz, tx, ty, tz) in ctrl.last["wrenches"].items():
        foot = robot.feet[side]
        assert fz >= cfg["min_normal_force"] - 1e-6
        assert abs(fx) <= mu * fz + 1e-6 and abs(fy) <= mu * fz + 1e-6
        cop = np.array([-ty / fz, tx / fz])
        assert abs(cop[0]) <= cfg["cop_margin"] * foot.length / 2 + 1e-9
        assert abs(cop[1]) <= cfg["cop_margin"] * foot.width / 2 + 1e-9


def test_standing_survives_the_issue_push_and_falls_under_a_large_one(robot):
    wbc = load(CONFIGS / "controllers" / "wbc.yaml")
    plan = standing_plan(robot)
    cfg = sim_cfg(hold_s=1.5)
    arrays, summary = simulate_plan(robot, plan, wbc, cfg)
    assert summary["upright"] and summary["final_base_drift_m"] < 0.005
    assert summary["gains"]["qp_failures"] == 0
    push = {"duration_s": 0.1, "direction": [0, 1, 0], "at": "hold", "delay_s": 0.3}
    cfg["push"] = dict(push, weight_fraction=0.1)
    arrays, summary = simulate_plan(robot, plan, wbc, cfg)
    assert summary["upright"]
    assert summary["push"]["force_n"] == pytest.approx(0.1 * robot.mass * 9.81, rel=1e-3)
    pushed = (arrays["t"] >= summary["push"]["start_s"]) & (arrays["t"] < summary["push"]["end_s"])
    assert pushed.sum() == 100
    assert np.abs(arrays["base_deviation"][:, 1]).max() > 1e-3  # the push moved the base
    cfg["push"] = dict(push, weight_fraction=1.5)
    _, summary = simulate_plan(robot, plan, wbc, cfg)
    assert not summary["upright"] and summary["fallen_at_s"] > summary["push"]["start_s"]


def test_push_window_needs_a_double_support_after_a_step(robot):
    plan = standing_plan(robot)
    ref = interpolate_plan(plan, dt=0.001, hold_s=0.5)
    assert push_window({"duration_s": 0.1, "at": "hold", "delay_s": 0.2}, ref, plan) == \
        pytest.approx((0.3, 0.4))
    with pytest.raises(ValueError, match="no double support after a single support"):
        push_window({"duration_s": 0.1, "at": "double_support"}, ref, plan)
    step = dict(plan, in_contact_right=np.array([True] * 3 + [False] * 4 + [True] * 3))
    start, end = push_window({"duration_s": 0.1, "at": "double_support", "delay_s": 0.01},
                             ref, step)
    assert start == pytest.approx(0.08) and end == pytest.approx(0.18)


def test_push_bisection_brackets_the_largest_survived_push(robot):
    plan = standing_plan(robot)
    pd = load(CONFIGS / "controllers" / "pd.yaml")
    push = {"duration_s": 0.1, "direction": [0, 1, 0], "at": "hold", "delay_s": 0.2}
    result = largest_push(robot, plan, pd, sim_cfg(hold_s=1.0), push, upper=1.5, tolerance=0.1)
    assert result["case"] == "bracketed"
    lo, hi = result["largest_survived"], result["smallest_fallen"]
    assert 0.0 < lo < hi <= 1.5 and hi - lo <= 0.1
    by_fraction = {t["weight_fraction"]: t["upright"] for t in result["tries"]}
    assert by_fraction[lo] and not by_fraction[hi]


@pytest.fixture(scope="module")
def short_jump_plan(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wbc_jump")
    exp, solvers = write_short_jump(folder, modes=("penalty",))
    generate.run(CONFIGS / "config.yaml", CONFIGS / "robots/talos.yaml", exp,
                 folder / "problem.json")
    solve.run(folder / "problem.json", solvers["penalty"], folder / "penalty.npz",
              folder / "penalty.json")
    sim = dict(sim_cfg(hold_s=1.0), progress_interval=0.5)
    (folder / "simulation.yaml").write_text(yaml.safe_dump(sim))
    return folder


def test_short_jump_upright_and_closer_to_the_plan_than_pd(short_jump_plan):
    folder = short_jump_plan
    out = {}
    for name in ("pd", "wbc"):
        out[name] = simulate.run(folder / "penalty.npz", folder / "penalty.json",
                                 CONFIGS / "robots/talos.yaml",
                                 CONFIGS / "controllers" / f"{name}.yaml",
                                 folder / f"{name}.npz", folder / f"{name}.json",
                                 sim_cfg_path=folder / "simulation.yaml")
    wbc = out["wbc"]
    assert wbc["upright"] and wbc["gains"]["qp_failures"] == 0
    arrays = np.load(folder / "wbc.npz")
    flight = ((arrays["contact_force_left"][:, 2] == 0) & (arrays["contact_force_right"][:, 2] == 0)
              & arrays["in_plan"])
    assert flight.sum() > 50  # the jump left the floor in MuJoCo
    assert wbc["max_base_deviation"] < out["pd"]["max_base_deviation"]
    assert wbc["joint_rmse"]["plan"] < 0.05


@pytest.mark.parametrize("change, key", [({"damping": "implicit"}, "damping"),
                                         ({"gains": {"default": {"kp": 1, "kd": 1}}}, "gains"),
                                         ({"tasks": None}, "tasks")])
def test_bad_wbc_config_is_refused_naming_the_key(tmp_path, change, key):
    from wbto.config import ConfigError, load_config
    cfg = load(CONFIGS / "controllers" / "wbc.yaml")
    cfg.update(change)
    cfg = {k: v for k, v in cfg.items() if v is not None}
    path = tmp_path / "wbc.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match=key):
        load_config(path, "controller")


def test_push_study_stage_on_a_saved_jump(short_jump_plan):
    from wbto.pipeline import push as push_stage
    folder = short_jump_plan
    study = {"push": {"duration_s": 0.1, "direction": [0, 1, 0], "delay_s": 0.3},
             "at": ["hold", "double_support"], "upper": 1.0, "tolerance": 0.25}
    result = push_stage.run(folder / "penalty.npz", folder / "penalty.json",
                            CONFIGS / "robots/talos.yaml", CONFIGS / "controllers/wbc.yaml",
                            folder / "push.json", study,
                            sim_cfg_path=folder / "simulation.yaml",
                            timing_json=folder / "push_timing.json")
    hold = result["results"]["hold"]
    assert hold["case"] in ("bracketed", "survives_upper")
    assert hold["tries"][0] == {"weight_fraction": 0.0, "upright": True, "fallen_at_s": None}
    assert hold["case"] != "bracketed" or hold["smallest_fallen"] - hold["largest_survived"] <= 0.25
    assert result["results"]["double_support"]["case"] == "not_applicable"  # a jump, no step
    import json
    assert json.loads((folder / "push.json").read_text()) == result
    assert "wall_s" in json.loads((folder / "push_timing.json").read_text())


@pytest.mark.parametrize("name", ["pd", "feedback", "wbc"])
def test_every_controller_on_the_short_jump_with_the_issue_push(short_jump_plan, name):
    """Each controller of configs/controllers/ tracks the short jump (the feedback with the
    solver's Riccati gains saved in the plan) and stays upright through a push of 0.1 x the
    weight for 0.1 s along +y during the hold; the push is in the result."""
    folder = short_jump_plan
    sim = load(folder / "simulation.yaml")
    sim["push"] = {"weight_fraction": 0.1, "duration_s": 0.1, "direction": [0, 1, 0],
                   "at": "hold", "delay_s": 0.3}
    (folder / f"push_{name}.yaml").write_text(yaml.safe_dump(sim))
    out = simulate.run(folder / "penalty.npz", folder / "penalty.json",
                       CONFIGS / "robots/talos.yaml", CONFIGS / "controllers" / f"{name}.yaml",
                       folder / f"push_{name}.npz", folder / f"push_{name}.json",
                       sim_cfg_path=folder / f"push_{name}.yaml")
    assert out["controller"] == name and out["upright"], out["fallen_at_s"]
    assert out["push"]["force_n"] > 0 and out["push"]["start_s"] >= out["plan_duration_s"]
    arrays = np.load(folder / f"push_{name}.npz")
    flight = ((arrays["contact_force_left"][:, 2] == 0) & (arrays["contact_force_right"][:, 2] == 0)
              & arrays["in_plan"])
    assert flight.sum() > 50  # the jump left the floor in MuJoCo
