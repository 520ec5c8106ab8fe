"""Simulate a saved plan in MuJoCo with a tracking controller and measure the tracking."""
from __future__ import annotations

import sys
import time

import mujoco
import numpy as np

from .controllers import controller_kind, make_controller
from .interpolation import interpolate_plan
from .mapping import StateMap
from .mjcf import build_model, sole_contact_forces


def _tilt(q: np.ndarray) -> float:
    """Angle (rad) between the base z axis and the world vertical."""
    zz = StateMap.base_rotation(q)[2, 2]
    return float(np.arccos(np.clip(zz, -1.0, 1.0)))


def simulate_plan(robot, plan: dict, controller_cfg: dict, sim_cfg: dict) -> tuple:
    """Track ``plan`` in MuJoCo; returns (arrays, summary).

    ``plan`` holds the solution arrays (``t``, ``xs``, ``us``, optional ``K``, ``knot_kind``) of
    docs/data-format.md; ``controller_cfg`` a ``configs/controllers/*.yaml`` mapping;
    ``sim_cfg`` the ``configs/simulation.yaml`` mapping. ``arrays`` has the Validation npz keys
    (plus ``contact_force_left``/``_right`` (M, 3), world-frame floor forces on the soles, and
    ``in_plan`` (M,) bool); ``summary`` the Validation JSON keys except provenance.
    """
    dt = float(sim_cfg.get("dt", 0.001))
    mj = build_model(robot, sim_cfg)
    model = mj.model
    if abs(model.opt.timestep - dt) > 1e-15:
        raise ValueError("model timestep differs from sim_cfg.dt")
    data = mujoco.MjData(model)
    smap = StateMap(robot, model)
    hold = float(sim_cfg.get("hold_time", 0.0))
    controls = str(sim_cfg.get("controls", "cubic"))
    reference = interpolate_plan(plan, dt=dt, hold_time=hold, controls=controls,
                                 gains=controller_kind(controller_cfg) == "feedback")
    controller = make_controller(robot, controller_cfg, reference)

    xs0 = np.asarray(plan["xs"], float)[0]
    nq, nu = robot.model.nq, robot.nu
    data.qpos[:], data.qvel[:] = smap.to_mujoco(xs0[:nq], xs0[nq:])
    mujoco.mj_forward(model, data)

    fall_cfg = sim_cfg.get("fall") or {}
    min_height = float(fall_cfg.get("min_base_height_fraction", 0.5)) * float(robot.q_nominal[2])
    max_tilt = np.deg2rad(float(fall_cfg.get("max_tilt_deg", 45.0)))
    progress = float(sim_cfg.get("progress_interval", 0.25))

    m = len(reference)
    out = {key: np.zeros((m, nu)) for key in ("q_sim", "v_sim", "tau")}
    base_sim = np.zeros((m, 3))
    forces = {side: np.zeros((m, 3)) for side in mj.sole_geoms}
    fallen_at = None
    next_report = progress
    wall0 = time.perf_counter()
    for k in range(m):
        q, v = smap.to_pinocchio(data.qpos, data.qvel)
        tau = controller(k, q, v)
        out["q_sim"][k], out["v_sim"][k], out["tau"][k] = q[7:], v[6:], tau
        base_sim[k] = q[:3]
        for side, f in sole_contact_forces(mj, data).items():
            forces[side][k] = f
        if fallen_at is None and (q[2] < min_height or _tilt(q) > max_tilt):
            fallen_at = float(reference.t[k])
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
        sim_t = (k + 1) * dt
        if progress > 0 and sim_t >= next_report - 1e-9:
            print(f"[simulate] {robot.name}: t = {sim_t:.2f} / {m * dt:.2f} s",
                  file=sys.stderr, flush=True)
            next_report += progress
        if not np.all(np.isfinite(data.qpos)):
            raise FloatingPointError(f"MuJoCo state diverged at t = {reference.t[k]:.3f} s")
    wall = time.perf_counter() - wall0

    q_ref, v_ref = reference.q[:, 7:], reference.v[:, 6:]
    base_ref = reference.q[:, :3]
    deviation = base_sim - base_ref
    arrays = {"t": reference.t, "q_ref": q_ref, "q_sim": out["q_sim"], "v_ref": v_ref,
              "v_sim": out["v_sim"], "tau": out["tau"], "base_ref": base_ref,
              "base_sim": base_sim, "base_deviation": deviation,
              "contact_force_left": forces.get("left", np.zeros((m, 3))),
              "contact_force_right": forces.get("right", np.zeros((m, 3))),
              "in_plan": reference.in_plan}
    err = out["q_sim"] - q_ref
    per_joint = np.sqrt(np.mean(err ** 2, axis=0))
    dev_norm = np.linalg.norm(deviation, axis=1)
    saturated = np.isclose(np.abs(out["tau"]), robot.torque_limits[None, :], rtol=0, atol=1e-9)
    summary = {
        "controller": controller.name,
        "gains": controller.gains_summary(),
        "joint_rmse": {"overall": float(np.sqrt(np.mean(err ** 2))),
                       "per_joint": dict(zip(robot.actuated_joints, per_joint.tolist()))},
        "max_base_deviation": float(dev_norm.max()),
        "final_base_deviation": float(dev_norm[-1]),
        "upright": fallen_at is None,
        "fallen_at_s": fallen_at,
        "real_time_factor": float(m * dt / wall) if wall > 0 else None,
        "sim_dt": dt,
        "integrator": str(sim_cfg.get("integrator", "implicitfast")),
        "duration_s": float(m * dt),
        "plan_duration_s": float(np.ptp(np.asarray(plan["t"], float))),
        "hold_time_s": hold,
        "controls_interpolation": controls,
        "torque_saturation_fraction": float(saturated.mean()),
        "dropped_meshes": list(mj.dropped_meshes),
    }
    return arrays, summary
