"""MuJoCo model built from the URDF vs the reduced Pinocchio model; state map; interpolation."""
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from wbto.robots import is_available, load_robot
from wbto.simulation import StateMap, build_model
from wbto.simulation.interpolation import interpolate_plan, segments

ROOT = Path(__file__).resolve().parents[1]
CASES = [("talos", "arms_free"), ("talos", "fixed_arms"), ("rh5", "arms_free"),
         ("rh5", "fixed_arms")]
TOL = 1e-8


def robot_cfg(name):
    return yaml.safe_load((ROOT / "configs" / "robots" / f"{name}.yaml").read_text())


def sim_cfg():
    return yaml.safe_load((ROOT / "configs" / "simulation.yaml").read_text())


_CACHE = {}


def robot_and_model(name, reduction):
    if (name, reduction) not in _CACHE:
        cfg = robot_cfg(name)
        if not is_available(cfg):
            pytest.skip(f"robot '{name}' unavailable: set WBTO_RH5_DIR or provide "
                        f"{cfg.get('default_dir')}")
        robot = load_robot(cfg, reduction)
        _CACHE[(name, reduction)] = (robot, build_model(robot, sim_cfg()))
    return _CACHE[(name, reduction)]


def random_state(robot, rng):
    lo, hi = robot.position_limits
    q = np.concatenate([rng.uniform(-1.0, 1.0, 3), pin.Quaternion(
        pin.SE3.Random().rotation).coeffs(), rng.uniform(lo, hi)])
    v = rng.normal(size=robot.model.nv)
    return q, v


@pytest.mark.parametrize("name,reduction", CASES)
def test_mass_matrix_and_gravity_match(name, reduction):
    robot, mj = robot_and_model(name, reduction)
    model, data = mj.model, mujoco.MjData(mj.model)
    smap = StateMap(robot, model)
    assert model.nv == robot.model.nv and model.nu == robot.nu
    assert model.njnt == robot.nu + 1  # free joint + actuated joints: locked joints removed
    assert abs(model.body_mass.sum() - robot.mass) < 1e-9
    pdata = robot.model.createData()
    rng = np.random.default_rng(7)
    for _ in range(4):
        q, _ = random_state(robot, rng)
        data.qpos[:] = smap.qpos(q)
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        m_mj = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m_mj)
        a = smap.velocity_map(q)
        m_pin = pin.crba(robot.model, pdata, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(robot.model, pdata, q)
        np.testing.assert_allclose(a.T @ m_mj @ a, m_pin, rtol=0, atol=TOL)
        np.testing.assert_allclose(a.T @ data.qfrc_bias, g_pin, rtol=0, atol=TOL)


@pytest.mark.parametrize("name,reduction", CASES)
def test_kinematics_match(name, reduction):
    """Sole frames: MuJoCo sole box bottom centre == Pinocchio sole frame."""
    robot, mj = robot_and_model(name, reduction)
    model, data = mj.model, mujoco.MjData(mj.model)
    smap = StateMap(robot, model)
    pdata = robot.model.createData()
    q, _ = random_state(robot, np.random.default_rng(3))
    data.qpos[:] = smap.qpos(q)
    mujoco.mj_forward(model, data)
    pin.framesForwardKinematics(robot.model, pdata, q)
    for side, foot in robot.feet.items():
        gid = mj.sole_geoms[side]
        rot = data.geom_xmat[gid].reshape(3, 3)
        bottom = data.geom_xpos[gid] - rot[:, 2] * model.geom_size[gid, 2]
        oMf = pdata.oMf[foot.frame_id]
        np.testing.assert_allclose(bottom, oMf.translation, atol=1e-10)
        np.testing.assert_allclose(rot, oMf.rotation, atol=1e-10)
        np.testing.assert_allclose(model.geom_size[gid, :2], [foot.length / 2, foot.width / 2])


@pytest.mark.parametrize("name", ["talos", "rh5"])
def test_meshes_load(name):
    robot, mj = robot_and_model(name, "arms_free")
    assert mj.model.nmesh > 0  # visual meshes (STL) were loaded
    # only sole-vs-floor contacts are possible
    collide = (mj.model.geom_contype != 0) | (mj.model.geom_conaffinity != 0)
    assert set(np.flatnonzero(collide)) == set(mj.sole_geoms.values()) | {mj.floor_geom}


def test_actuators_follow_actuated_joints():
    """One general actuator per joint: force = ctrl + b1 q + b2 qdot, clipped to the limit."""
    robot, mj = robot_and_model("talos", "arms_free")
    model = mj.model
    for i, name in enumerate(robot.actuated_joints):
        assert model.joint(model.actuator_trnid[i, 0]).name == name
        assert model.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED
        assert model.actuator_gainprm[i, 0] == 1.0
        assert model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE
        np.testing.assert_allclose(model.actuator_biasprm[i, :3], 0.0)
        assert not model.actuator_ctrllimited[i] and model.actuator_forcelimited[i]
        np.testing.assert_allclose(model.actuator_forcerange[i],
                                   [-robot.torque_limits[i], robot.torque_limits[i]])


def test_actuator_pd_law_and_clipping():
    """With biasprm = (0, -kp, -kd) the actuator force is the PD law, clipped to the limit."""
    robot, mj = robot_and_model("talos", "fixed_arms")
    model = mj.model
    data = mujoco.MjData(model)
    smap = StateMap(robot, model)
    kp, kd = 300.0, 7.0
    saved = model.actuator_biasprm.copy()
    try:
        model.actuator_biasprm[:, 1], model.actuator_biasprm[:, 2] = -kp, -kd
        rng = np.random.default_rng(1)
        q, v = robot.q_nominal.copy(), 0.2 * rng.normal(size=robot.model.nv)
        q_ref = q[7:] + 0.01 * rng.normal(size=robot.nu)
        v_ref = 0.1 * rng.normal(size=robot.nu)
        u = 5.0 * rng.normal(size=robot.nu)
        data.qpos[:], data.qvel[:] = smap.to_mujoco(q, v)
        data.ctrl[:] = u + kp * q_ref + kd * v_ref
        mujoco.mj_forward(model, data)
        tau = u + kp * (q_ref - q[7:]) + kd * (v_ref - v[6:])
        limits = robot.torque_limits
        np.testing.assert_allclose(data.actuator_force, np.clip(tau, -limits, limits), atol=1e-9)
        data.ctrl[:] = 10.0 * limits + kp * q[7:]  # far beyond the limit: clipped
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.actuator_force, limits, atol=1e-9)
    finally:
        model.actuator_biasprm[:] = saved


def test_state_map_round_trip():
    robot, mj = robot_and_model("talos", "arms_free")
    smap = StateMap(robot, mj.model)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, v = random_state(robot, rng)
        qpos, qvel = smap.to_mujoco(q, v)
        q2, v2 = smap.to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-14)
        np.testing.assert_allclose(v2, v, atol=1e-12)
        np.testing.assert_allclose(qpos[3:7], [q[6], q[3], q[4], q[5]])
        np.testing.assert_allclose(qvel, smap.velocity_map(q) @ v, atol=1e-12)


def test_state_map_velocity_is_world_linear():
    """MuJoCo free-joint linear velocity is the world-frame velocity of the base origin."""
    robot, mj = robot_and_model("talos", "fixed_arms")
    model, data = mj.model, mujoco.MjData(mj.model)
    smap = StateMap(robot, model)
    q, v = random_state(robot, np.random.default_rng(5))
    data.qpos[:], data.qvel[:] = smap.to_mujoco(q, v)
    mujoco.mj_forward(model, data)
    pdata = robot.model.createData()
    pin.forwardKinematics(robot.model, pdata, q, v)
    world = pin.getFrameVelocity(robot.model, pdata, robot.model.getFrameId("root_joint"),
                                 pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(data.qvel[:3], world.linear, atol=1e-12)


def _plan_with_impulse(robot):
    rng = np.random.default_rng(2)
    n = 12
    t = np.arange(n + 1) * 0.02
    t[7:] -= 0.02  # knot 6 is an impulse knot: same time as knot 7
    kinds = np.array(["contact"] * n)
    kinds[6] = "impulse"
    xs = np.tile(robot.x_nominal, (n + 1, 1))
    nq = robot.model.nq
    xs[:, 7:nq] += 0.1 * np.sin(np.outer(t, np.arange(1, robot.nu + 1)))
    xs[:, :3] += np.outer(t, [0.1, 0.0, 0.3])
    xs[:, nq:] = rng.normal(size=(n + 1, robot.model.nv))
    xs[7, 7:nq] = xs[6, 7:nq]  # the impulse keeps the configuration
    xs[7, :3] = xs[6, :3]
    us = rng.normal(size=(n, robot.nu))
    us[6] = 0.0
    return {"t": t, "xs": xs, "us": us, "knot_kind": kinds}


def test_spline_reproduces_knots():
    robot, _ = robot_and_model("talos", "fixed_arms")
    plan = _plan_with_impulse(robot)
    t, xs, us, nq = plan["t"], plan["xs"], plan["us"], robot.model.nq
    assert segments(t, plan["knot_kind"]) == [list(range(0, 7)), list(range(7, 13))]
    ref = interpolate_plan(plan, dt=0.001, hold_s=0.01, controls="cubic")
    assert len(ref) == int(round((t[-1] - t[0]) / 0.001)) + 1 + 10
    assert np.all(np.diff(ref.t) > 0)
    for k in range(len(t)):
        i = int(round((t[k] - t[0]) / 0.001))
        np.testing.assert_allclose(ref.q[i], xs[k, :nq], atol=1e-12)
        if k != 6:  # at the impulse time the post-impulse state (knot 7) is used
            np.testing.assert_allclose(ref.v[i], xs[k, nq:], atol=1e-12)
            if k < len(us):
                np.testing.assert_allclose(ref.u[i], us[k], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(ref.q[:, 3:7], axis=1), 1.0, atol=1e-14)
    # hold: last configuration, zero velocity
    np.testing.assert_allclose(ref.q[-1], xs[-1, :nq])
    np.testing.assert_allclose(ref.v[-1], 0.0)
    assert not ref.in_plan[-1] and ref.in_plan[len(ref) - 11]
    zoh = interpolate_plan(plan, dt=0.001, controls="zoh")
    np.testing.assert_allclose(zoh.u[5], us[0])


def test_base_rotation_matches_pinocchio():
    """StateMap.base_rotation (closed form) = Pinocchio's rotation of the normalised quaternion,
    also for a quaternion that is not of unit norm."""
    rng = np.random.default_rng(3)
    for scale in (1.0, 0.7, 1.3):
        quat = pin.Quaternion(pin.SE3.Random().rotation).coeffs() * scale
        q = np.concatenate([rng.normal(size=3), quat])
        expected = pin.Quaternion(quat / np.linalg.norm(quat)).toRotationMatrix()
        np.testing.assert_allclose(StateMap.base_rotation(q), expected, atol=1e-14)


@pytest.mark.parametrize("cone", ["elliptic", "pyramidal"])
def test_sole_force_sensors_match_contact_sum(cone):
    """The contact sensors (floor -> sole, net force, world frame) read by sole_contact_forces
    equal the per-contact sum of mj_contactForce (sole_contact_forces_reference) at every step
    of an unactuated robot released in its nominal pose and pushed sideways (it collapses)."""
    from wbto.simulation.mjcf import sole_contact_forces, sole_contact_forces_reference

    robot, _ = robot_and_model("talos", "fixed_arms")
    cfg = sim_cfg()
    cfg["contact"] = dict(cfg["contact"], cone=cone)
    mj = build_model(robot, cfg)
    model, data = mj.model, mujoco.MjData(mj.model)
    smap = StateMap(robot, model)
    data.qpos[:] = smap.qpos(robot.q_nominal)
    mujoco.mj_forward(model, data)
    weight = robot.mass * 9.81
    worst, touched, peak = 0.0, 0, 0.0
    for k in range(400):
        data.xfrc_applied[smap.root_body, :3] = [0.0, 0.1 * weight, 0.0] if k < 100 else 0.0
        mujoco.mj_step(model, data)
        fast, ref = sole_contact_forces(mj, data), sole_contact_forces_reference(mj, data)
        assert set(fast) == set(ref) == {"left", "right"}
        worst = max(worst, max(float(np.abs(fast[s] - ref[s]).max()) for s in fast))
        touched += int(any(np.abs(ref[s]).sum() > 0 for s in ref))
        peak = max(peak, float(sum(ref.values())[2]))
    assert touched > 350  # (the first steps settle the soles onto the floor)
    assert worst <= 1e-9 * weight
    assert peak > 0.5 * weight  # the soles did carry the robot
