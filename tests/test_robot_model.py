"""Robot model details: rotor inertia (armature) and the thesis's RH5 joint-limit overrides.

* Talos: armature = rotor inertia x gear ratio^2 from the SRDF's ``<rotor_params>``, kept on the
  reduced model, used by Pinocchio's crba / aba / constraintDynamics / impulseDynamics and copied
  into the MuJoCo joints (mass matrices equal).
* RH5: no rotor data (armature 0); the ``joint_limits`` of configs/robots/rh5.yaml replace the
  URDF's position, velocity and torque limits.
"""
import copy
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from wbto.config.validate import ConfigError, check, load_config
from wbto.dynamics.contact import constraint_buffers, rigid_contact_models
from wbto.robots import is_available, load_robot, robot_root
from wbto.robots.loader import full_model
from wbto.simulation import StateMap, build_model

ROOT = Path(__file__).resolve().parents[1]
TALOS_LEGS = [f"leg_{side}_{i}_joint" for side in ("left", "right") for i in range(1, 7)]

# the thesis's RH5 limits: joint -> ((lower, upper) rad, velocity rad/s, torque N m)
THESIS_RH5_LIMITS = {
    "BodyPitch": ((-0.367, 0.489), 2.321, 140.0),
    "BodyRoll": ((-0.402, 0.402), 2.321, 140.0),
    "BodyYaw": ((-0.523567, 0.523567), 1.8326, 23.0),
    "ALShoulder1": ((-3.0543, 3.0543), 1.8326, 135.0),
    "ARShoulder1": ((-3.0543, 3.0543), 1.8326, 135.0),
    "ALShoulder2": ((-0.5236, 1.571), 1.8326, 167.0),
    "ARShoulder2": ((-1.571, 0.5236), 1.8326, 167.0),
    "ALShoulder3": ((-3.0543, 3.0543), 1.8326, 53.0),
    "ARShoulder3": ((-3.0543, 3.0543), 1.8326, 53.0),
    "LLHip1": ((-0.7854, 0.7854), 1.8326, 135.0),
    "LRHip1": ((-0.7854, 0.7854), 1.8326, 135.0),
    "LLHip2": ((-0.4363, 0.8727), 1.8326, 135.0),
    "LRHip2": ((-0.8727, 0.4363), 1.8326, 135.0),
    "LLHip3": ((-1.16, 0.28), 2.321, 378.0),
    "LRHip3": ((-1.16, 0.28), 2.321, 378.0),
    "LLKnee": ((-0.026, 1.43), 4.642, 325.0),
    "LRKnee": ((-0.026, 1.43), 4.642, 325.0),
    "LLAnkleRoll": ((-0.99483767, 0.99483767), 6.0, 200.0),
    "LRAnkleRoll": ((-0.99483767, 0.99483767), 6.0, 200.0),
    "LLAnklePitch": ((-0.89884456, 0.78539816), 6.0, 200.0),
    "LRAnklePitch": ((-0.89884456, 0.78539816), 6.0, 200.0),
}


def robot_cfg(name):
    return yaml.safe_load((ROOT / "configs" / "robots" / f"{name}.yaml").read_text())


_ROBOTS, _MJ = {}, {}


def robot(name, reduction="arms_free"):
    if (name, reduction) not in _ROBOTS:
        cfg = robot_cfg(name)
        if not is_available(cfg):
            pytest.skip(f"robot '{name}' unavailable: set WBTO_RH5_DIR or provide "
                        f"{cfg.get('default_dir')}")
        _ROBOTS[(name, reduction)] = load_robot(cfg, reduction)
    return _ROBOTS[(name, reduction)]


def mujoco_robot(name, reduction="arms_free"):
    if (name, reduction) not in _MJ:
        sim = load_config(ROOT / "configs" / "simulation.yaml", "simulation")
        _MJ[(name, reduction)] = build_model(robot(name, reduction), sim)
    return _MJ[(name, reduction)]


def symmetric(m):
    return np.triu(m) + np.triu(m, 1).T


def without_armature(model):
    m0 = model.copy()
    m0.armature = np.zeros(model.nv)
    return m0


def srdf_rotor_params(cfg):
    """joint name -> (rotor inertia, gear ratio), read from the SRDF text itself."""
    tree = ET.parse(robot_root(cfg) / cfg["srdf"])
    return {j.get("name"): (float(j.get("mass")), float(j.get("gear_ratio")))
            for j in tree.getroot().iter("joint") if j.get("gear_ratio") is not None}


def test_configs_validate():
    for name in ("talos", "rh5"):
        load_config(ROOT / "configs" / "robots" / f"{name}.yaml", "robot")
    cfg = robot_cfg("rh5")
    bad = copy.deepcopy(cfg)
    bad["rotor_inertia"] = {"source": "urdf"}
    with pytest.raises(ConfigError, match=r"rotor_inertia.source = 'urdf' is invalid: must be "
                                          r"one of srdf, config, none"):
        check(bad, "robot", "rh5.yaml")
    bad = copy.deepcopy(cfg)
    bad["rotor_inertia"] = {"source": "srdf"}  # RH5 has no srdf key
    with pytest.raises(ConfigError, match=r"srdf: missing required key"):
        check(bad, "robot", "rh5.yaml")
    bad = copy.deepcopy(cfg)
    bad["joint_limits"]["LLKnee"]["velocity"] = 0
    with pytest.raises(ConfigError, match=r"joint_limits.LLKnee.velocity = 0 is invalid: must be > 0"):
        check(bad, "robot", "rh5.yaml")
    bad = copy.deepcopy(cfg)
    bad["joint_limits"]["LLKnee"]["position"] = [0.1]
    with pytest.raises(ConfigError, match=r"joint_limits.LLKnee.position = \[0.1\] is invalid"):
        check(bad, "robot", "rh5.yaml")


# ------------------------------------------------------------------------------------------------
# rotor inertia

@pytest.mark.parametrize("reduction", ["arms_free", "fixed_arms"])
def test_talos_armature_is_rotor_inertia_times_gear_ratio_squared(reduction):
    cfg = robot_cfg("talos")
    rob = robot("talos", reduction)
    params = srdf_rotor_params(cfg)
    model = rob.model
    assert rob.armature.shape == (rob.nu,)
    np.testing.assert_array_equal(model.armature[:6], 0.0)  # free flyer
    for name in TALOS_LEGS:
        assert name in rob.actuated_joints
    for i, name in enumerate(rob.actuated_joints):
        inertia, gear = params[name]
        idx_v = model.joints[model.getJointId(name)].idx_v
        assert rob.armature[i] == model.armature[idx_v]
        np.testing.assert_allclose(model.armature[idx_v], inertia * gear ** 2, rtol=1e-14)
        np.testing.assert_allclose(model.rotorInertia[idx_v], inertia, rtol=1e-14)
        np.testing.assert_allclose(model.rotorGearRatio[idx_v], gear, rtol=1e-14)
        if name in TALOS_LEGS:
            assert model.armature[idx_v] > 0.0
    # the same values as pinocchio's own reader on the full model, by joint name
    full, _, _ = full_model(cfg)
    pin.loadRotorParameters(full, str(robot_root(cfg) / cfg["srdf"]), False)
    for name in rob.actuated_joints:
        jf, jr = full.getJointId(name), model.getJointId(name)
        np.testing.assert_allclose(
            model.armature[model.joints[jr].idx_v],
            full.rotorInertia[full.joints[jf].idx_v] * full.rotorGearRatio[full.joints[jf].idx_v] ** 2,
            rtol=1e-14)


def test_pinocchio_dynamics_include_armature():
    """crba diagonal, aba, constraintDynamics and impulseDynamics all use the armature."""
    rob = robot("talos")
    model, data = rob.model, rob.model.createData()
    m0 = without_armature(model)
    d0 = m0.createData()
    rng = np.random.default_rng(4)
    q = rob.q_nominal.copy()
    q[7:] += rng.uniform(-0.1, 0.1, rob.nu)
    v = rng.normal(size=model.nv)
    tau = np.concatenate([np.zeros(6), rng.normal(size=rob.nu) * 20])

    mass = symmetric(pin.crba(model, data, q))
    mass0 = symmetric(pin.crba(m0, d0, q))
    np.testing.assert_allclose(mass - mass0, np.diag(model.armature), rtol=0, atol=1e-12)

    bias = pin.rnea(model, data, q, v, np.zeros(model.nv))
    acc = pin.aba(model, data, q, v, tau)
    np.testing.assert_allclose(acc, np.linalg.solve(mass, tau - bias), rtol=0, atol=1e-9)
    assert np.abs(acc - pin.aba(m0, d0, q, v, tau)).max() > 1.0  # the armature matters
    # the ABA derivative w.r.t. tau is M^-1 with armature
    pin.computeABADerivatives(model, data, q, v, tau)
    np.testing.assert_allclose(symmetric(np.array(data.Minv)) @ mass, np.eye(model.nv),
                               rtol=0, atol=1e-9)

    # rigid 6D contacts of both soles, the project's KKT contact dynamics
    fids = [foot.frame_id for foot in rob.feet.values()]
    pin.framesForwardKinematics(model, data, q)
    placements = [data.oMf[f].copy() for f in fids]
    contacts = rigid_contact_models(model, fids, placements, 0.0, 0.0)
    cdata, cdatas, prox = constraint_buffers(model, contacts)
    acc_c = pin.constraintDynamics(model, cdata, q, v, tau, contacts, cdatas, prox)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    jac = np.vstack([pin.getFrameJacobian(model, data, f, pin.LOCAL) for f in fids])
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    drift = np.concatenate([pin.getFrameAcceleration(model, data, f, pin.LOCAL).vector
                            for f in fids])
    nc = jac.shape[0]
    kkt = np.block([[mass, jac.T], [jac, np.zeros((nc, nc))]])
    sol = np.linalg.solve(kkt, np.concatenate([tau - bias, -drift]))
    np.testing.assert_allclose(acc_c, sol[:model.nv], rtol=0, atol=1e-8)
    np.testing.assert_allclose(np.array(cdata.lambda_c), -sol[model.nv:], rtol=0, atol=1e-7)
    contacts0 = rigid_contact_models(m0, fids, placements, 0.0, 0.0)
    cdata0, cdatas0, prox0 = constraint_buffers(m0, contacts0)
    acc_c0 = pin.constraintDynamics(m0, cdata0, q, v, tau, contacts0, cdatas0, prox0)
    assert np.abs(acc_c - acc_c0).max() > 1.0

    # impulse (restitution 0): M (v+ - v) = J^T Lambda, J v+ = 0
    v_plus = pin.impulseDynamics(model, cdata, q, v, contacts, cdatas, 0.0, prox)
    sol = np.linalg.solve(kkt, np.concatenate([mass @ v, np.zeros(nc)]))
    np.testing.assert_allclose(v_plus, sol[:model.nv], rtol=0, atol=1e-9)


def test_mujoco_armature_and_mass_matrix_match_pinocchio():
    rob = robot("talos")
    mj = mujoco_robot("talos")
    model, data = mj.model, mujoco.MjData(mj.model)
    pmodel = rob.model
    for name in rob.actuated_joints:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert model.dof_armature[model.jnt_dofadr[jid]] == \
            pmodel.armature[pmodel.joints[pmodel.getJointId(name)].idx_v], name
    free_dofs = slice(0, 6)
    np.testing.assert_array_equal(model.dof_armature[free_dofs], 0.0)

    q = rob.q_nominal
    np.testing.assert_allclose(q[3:7], [0.0, 0.0, 0.0, 1.0])  # identity base rotation
    smap = StateMap(rob, model)
    data.qpos[:] = smap.qpos(q)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    m_mj = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m_mj)
    a = smap.velocity_map(q)
    m_pin = symmetric(pin.crba(pmodel, pmodel.createData(), q))
    np.testing.assert_allclose(a.T @ m_mj @ a, m_pin, rtol=0, atol=1e-10)
    m_pin0 = symmetric(pin.crba(without_armature(pmodel), pmodel.createData(), q))
    assert np.abs(a.T @ m_mj @ a - m_pin0).max() > 0.05  # the armature is really in both


def test_rh5_has_no_armature():
    rob = robot("rh5")
    np.testing.assert_array_equal(rob.model.armature, 0.0)
    np.testing.assert_array_equal(mujoco_robot("rh5").model.dof_armature, 0.0)


# ------------------------------------------------------------------------------------------------
# RH5 joint limits

@pytest.mark.parametrize("reduction", ["arms_free", "fixed_arms"])
def test_rh5_joint_limits_are_the_thesis_limits(reduction):
    rob = robot("rh5", reduction)
    lo, hi = rob.position_limits
    names = list(rob.actuated_joints)
    for name in names:
        assert name in THESIS_RH5_LIMITS, f"{name} has no thesis limit"
    for name, ((lower, upper), velocity, torque) in THESIS_RH5_LIMITS.items():
        if name not in names:
            assert reduction == "fixed_arms" and name[:2] in ("AL", "AR")
            continue
        i = names.index(name)
        assert (lo[i], hi[i]) == (lower, upper), name
        assert rob.velocity_limits[i] == velocity, name
        assert rob.torque_limits[i] == torque, name
        idx_v = rob.model.joints[rob.model.getJointId(name)].idx_v
        assert rob.model.upperVelocityLimit[idx_v] == velocity
        assert abs(rob.model.lowerVelocityLimit[idx_v]) == velocity  # pinocchio 4 stores +v
        assert (rob.model.lowerEffortLimit[idx_v], rob.model.upperEffortLimit[idx_v]) == \
            (-torque, torque)
    # the override is active: the URDF itself says 2.247 rad/s and 0..2.670 rad for the knee
    urdf, _, _ = full_model(robot_cfg("rh5"))
    knee = urdf.joints[urdf.getJointId("LLKnee")]
    assert urdf.velocityLimit[knee.idx_v] == pytest.approx(2.247)
    assert urdf.lowerPositionLimit[knee.idx_q] == 0.0
    # the nominal posture lies inside the limits
    assert np.all((rob.q_nominal[7:] >= lo) & (rob.q_nominal[7:] <= hi))


def test_rh5_mujoco_motors_follow_the_thesis_torque_limits():
    rob = robot("rh5")
    model = mujoco_robot("rh5").model
    for i, name in enumerate(rob.actuated_joints):
        assert model.joint(model.actuator_trnid[i, 0]).name == name
        torque = THESIS_RH5_LIMITS[name][2]
        assert model.actuator_forcelimited[i]
        np.testing.assert_array_equal(model.actuator_forcerange[i], [-torque, torque])
        if model.actuator_ctrllimited[i]:  # a torque-motor actuator limits ctrl as well
            np.testing.assert_array_equal(model.actuator_ctrlrange[i], [-torque, torque])


@pytest.mark.parametrize("limits,message", [
    ({"no_such_joint": {"velocity": 1.0}},
     r"joint_limits.no_such_joint: unknown joint 'no_such_joint'"),
    ({"leg_left_4_joint": {"position": [1.0, 0.5]}},
     r"joint_limits.leg_left_4_joint.position = \[1.0, 0.5\] is invalid: must be finite with "
     r"lower <= upper"),
    ({"leg_left_4_joint": {"velocity": 0.0}},
     r"joint_limits.leg_left_4_joint.velocity = 0.0 is invalid: must be a number > 0"),
    ({"leg_left_4_joint": {"torque": -5}},
     r"joint_limits.leg_left_4_joint.torque = -5 is invalid: must be a number > 0"),
    ({"leg_left_4_joint": {"speed": 1.0}},
     r"joint_limits.leg_left_4_joint.speed: unknown key \(allowed keys: position, torque, "
     r"velocity\)"),
])
def test_joint_limit_errors(limits, message):
    cfg = robot_cfg("talos")
    cfg["joint_limits"] = limits
    with pytest.raises(ValueError, match=message):
        load_robot(cfg, "fixed_arms")


def test_joint_limits_apply_to_any_robot():
    cfg = robot_cfg("talos")
    cfg["joint_limits"] = {"leg_left_4_joint": {"position": [0.0, 2.0], "velocity": 3.5,
                                                "torque": 250.0}}
    rob = load_robot(cfg, "fixed_arms")
    i = rob.actuated_joints.index("leg_left_4_joint")
    assert (rob.position_limits[0][i], rob.position_limits[1][i]) == (0.0, 2.0)
    assert rob.velocity_limits[i] == 3.5 and rob.torque_limits[i] == 250.0
    ref = robot("talos", "fixed_arms")
    j = rob.actuated_joints.index("leg_right_4_joint")  # untouched joint keeps its URDF limits
    assert rob.torque_limits[j] == ref.torque_limits[j]



def test_rh5_mujoco_joint_ranges_are_the_thesis_limits():
    """MuJoCo enforces the same (thesis) joint ranges as the planner, not the URDF's."""
    rob = robot("rh5")
    model = mujoco_robot("rh5").model
    lo, hi = rob.position_limits
    for i, name in enumerate(rob.actuated_joints):
        j = model.joint(name)
        assert j.limited[0] if np.ndim(j.limited) else j.limited
        np.testing.assert_allclose(j.range, [lo[i], hi[i]], rtol=0, atol=1e-12)
        np.testing.assert_allclose(j.range, THESIS_RH5_LIMITS[name][0], rtol=0, atol=1e-12)
