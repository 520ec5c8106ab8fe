"""The MuJoCo validation can fail, and does not fail for numerical reasons.

* No torque chatter: in flight the joint PD must not flip the applied torque's sign from one
  1 ms step to the next (the PD damping is integrated implicitly by MuJoCo; computed outside
  MuJoCo it is unstable for RH5's light distal joints, kd dt / I_eff = 2.9 > 2).
* A plan that cannot be held is reported as fallen, with the fall time; a standing plan is
  upright at the end of the full hold of configs/simulation.yaml.
"""
from pathlib import Path

import numpy as np
import pytest
import yaml

from wbto.robots import is_available, load_robot
from wbto.simulation.run import flight_mask, simulate_plan, torque_sign_flips

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
GRAVITY = 9.81
MAX_FLIP_FRACTION = 0.05  # per joint, over the flight steps


def load(path):
    return yaml.safe_load(Path(path).read_text())


_ROBOTS = {}


def robot(name):
    if name not in _ROBOTS:
        cfg = load(CONFIGS / "robots" / f"{name}.yaml")
        if not is_available(cfg):
            pytest.skip(f"robot '{name}' unavailable: set WBTO_RH5_DIR")
        _ROBOTS[name] = load_robot(cfg, "fixed_arms")
    return _ROBOTS[name]


def sim_cfg(hold_s=None):
    cfg = load(CONFIGS / "simulation.yaml")
    cfg["meshes"] = False
    if hold_s is not None:
        cfg["hold_s"] = hold_s
    return cfg


def pd_cfg(**changes):
    cfg = load(CONFIGS / "controllers" / "pd.yaml")
    cfg.update(changes)
    return cfg


def flight_plan(rob, duration=0.2, knot_dt=0.01, lift=0.3):
    """A saved-plan-like dict of a flight phase: the base starts ``lift`` above its standing
    height and falls freely (it never reaches the floor within ``duration``); the joints swing
    around the nominal posture (0.1 rad at 2.5 Hz, all together) with zero feed-forward torque."""
    n = int(round(duration / knot_dt))
    t = np.arange(n + 1) * knot_dt
    nq = rob.model.nq
    xs = np.tile(rob.x_nominal, (n + 1, 1))
    xs[:, 2] += lift - 0.5 * GRAVITY * t ** 2
    xs[:, nq + 2] = -GRAVITY * t  # base orientation is the identity: base frame = world
    w = 2.0 * np.pi / 0.4
    xs[:, 7:nq] += 0.1 * np.sin(w * t)[:, None]
    xs[:, nq + 6:] = 0.1 * w * np.cos(w * t)[:, None]
    return {"t": t, "xs": xs, "us": np.zeros((n, rob.nu)),
            "knot_kind": np.array(["contact"] * n)}


def static_torques(rob):
    """Joint torques holding the nominal posture (gravity split over both soles)."""
    import pinocchio as pin
    model, data, q = rob.model, rob.model.createData(), rob.q_nominal
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    jac = np.vstack([pin.getFrameJacobian(model, data, foot.frame_id, pin.LOCAL_WORLD_ALIGNED)
                     for foot in rob.feet.values()])
    wrenches = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
    return g[6:] - jac[:, 6:].T @ wrenches


def standing_plan(rob, duration=0.1, knot_dt=0.01):
    n = int(round(duration / knot_dt))
    return {"t": np.arange(n + 1) * knot_dt, "xs": np.tile(rob.x_nominal, (n + 1, 1)),
            "us": np.tile(static_torques(rob), (n, 1)), "knot_kind": np.array(["contact"] * n)}


def test_torque_sign_flips_counts_chatter_only():
    tau = np.array([[10.0, 0.1], [-10.0, -0.1], [10.0, 0.1], [9.0, 0.2]])
    fraction, pairs = torque_sign_flips(tau, np.ones(4, bool), np.array([100.0, 100.0]))
    assert pairs == 3
    np.testing.assert_allclose(fraction, [2 / 3, 0.0])  # 0.1 N m < 1 % of the limit: no chatter
    fraction, pairs = torque_sign_flips(tau, np.array([True, True, False, False]),
                                        np.array([100.0, 100.0]))
    assert pairs == 1 and fraction[0] == 1.0


@pytest.mark.parametrize("name", ["talos", "rh5"])
def test_no_torque_chatter_in_flight(name):
    """Applied joint torques (MuJoCo's actuator forces) in flight: sign flips between
    consecutive steps at < 5 % of the steps for every joint, and the PD tracks the swing."""
    rob = robot(name)
    arrays, summary = simulate_plan(rob, flight_plan(rob), pd_cfg(), sim_cfg(hold_s=0.0))
    flight = flight_mask(arrays["contact_force_left"], arrays["contact_force_right"])
    assert flight.all()  # the whole plan is a flight phase
    fraction, pairs = torque_sign_flips(arrays["tau"], flight, rob.torque_limits)
    assert pairs == len(flight) - 1
    worst = int(np.argmax(fraction))
    assert fraction[worst] < MAX_FLIP_FRACTION, (
        f"{rob.actuated_joints[worst]}: torque sign flips at {fraction[worst]:.0%} of the steps")
    assert summary["flight_torque_sign_flips"]["max_fraction"] == pytest.approx(fraction[worst])
    assert summary["joint_rmse"]["overall"] < 0.03


def test_explicit_damping_chatters_on_rh5():
    """The former scheme (PD torque computed outside MuJoCo) is unstable in RH5's flight: the
    chatter measure above detects it (why `damping: implicit` is the default)."""
    rob = robot("rh5")
    _, summary = simulate_plan(rob, flight_plan(rob), pd_cfg(damping="explicit"),
                               sim_cfg(hold_s=0.0))
    flips = summary["flight_torque_sign_flips"]
    assert flips["max_fraction"] > 0.5
    assert flips["worst_joint"].endswith("AnkleRoll")


@pytest.fixture(scope="module")
def hold_s():
    value = float(load(CONFIGS / "simulation.yaml")["hold_s"])
    assert value >= 3.0  # long enough to reveal slow falls
    return value


def test_standing_plan_is_upright_after_the_hold(hold_s):
    rob = robot("talos")
    arrays, summary = simulate_plan(rob, standing_plan(rob), pd_cfg(), sim_cfg())
    assert summary["hold_s"] == hold_s
    assert summary["duration_s"] == pytest.approx(0.101 + hold_s)
    assert (~arrays["in_plan"]).sum() == round(hold_s / 0.001)
    assert summary["upright"] and summary["fallen_at_s"] is None
    assert summary["final_base_drift_m"] < 0.01
    assert summary["final_tilt_deg"] < 1.0


def leaning_plan(rob):
    """Both ankle pitches ramp to +0.5 rad in 0.3 s: the body leans far over the feet."""
    plan = standing_plan(rob, duration=0.4)
    ramp = np.clip(plan["t"] / 0.3, 0.0, 1.0)
    for i, joint in enumerate(rob.actuated_joints):
        if joint in ("leg_left_5_joint", "leg_right_5_joint"):
            plan["xs"][:, 7 + i] += 0.5 * ramp
    return plan


@pytest.mark.parametrize("case", ["leaning", "zero_gains"])
def test_plan_that_cannot_be_held_is_reported_as_fallen(case, hold_s):
    rob = robot("talos")
    if case == "leaning":
        plan, controller = leaning_plan(rob), pd_cfg()
    else:  # feed-forward torques alone cannot balance the robot
        plan, controller = standing_plan(rob), pd_cfg(gains={"default": {"kp": 0.0, "kd": 0.0}})
    arrays, summary = simulate_plan(rob, plan, controller, sim_cfg())
    assert not summary["upright"]
    fallen = summary["fallen_at_s"]
    assert fallen is not None and 0.0 < fallen < summary["duration_s"]
    # the fall time is the first step beyond a fall threshold
    k = int(np.searchsorted(arrays["t"], fallen - 1e-9))
    thresholds = summary["fall_thresholds"]
    beyond = ((arrays["base_sim"][:, 2] < thresholds["min_base_height_m"])
              | (arrays["tilt_deg"] > thresholds["max_tilt_deg"]))
    assert beyond[k] and not beyond[:k].any()
    assert summary["final_tilt_deg"] > thresholds["max_tilt_deg"] or \
        arrays["base_sim"][-1, 2] < thresholds["min_base_height_m"]
    assert summary["final_base_drift_m"] > 0.1
