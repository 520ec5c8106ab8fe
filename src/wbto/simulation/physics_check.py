"""Independent physics check of a saved plan: its Newton-Euler equations recomputed by MuJoCo.

The planner writes states, torques and sole wrenches (docs/data-format.md). This module takes
only those saved arrays and the MuJoCo model of the same robot (:func:`build_model`) and checks,
with MuJoCo's own rigid-body algorithms (none of Pinocchio's dynamics), that

* every running knot ``k`` (``dt_k = t[k+1] - t[k] > 0``) satisfies the equations of motion

      M(q_k) qacc_k + c(q_k, qvel_k) = S' u_k + sum_feet J_foot(q_k)' (F, T)_foot,k     (nv,)

  with ``qacc_k`` the plan's (symplectic Euler) acceleration ``a_k = (v_{k+1} - v_k) / dt_k``
  expressed in MuJoCo's coordinates, the left side from ``mj_inverse`` (contacts, constraints
  and passive spring/damper forces disabled) and the right side from the planned torques on
  the actuated dofs plus each saved sole wrench applied at its sole frame with ``mj_applyFT``;
* every impulse knot (``dt_k = 0``) satisfies ``M(q_k) (qvel+ - qvel-) = sum_feet J' Lambda``
  with ``qvel-`` / ``qvel+`` from ``xs[k]`` / ``xs[k+1]`` (``mj_mulM``).

Coordinates. Pinocchio's free flyer has ``v = (R' pdot, omega_body, qdot)``; MuJoCo's free
joint ``qvel = (pdot, omega_body, qdot)`` (world linear, body angular velocity). With
``pdot = R v_lin`` and ``Rdot = R [omega]x``::

    qacc_lin = d/dt (R v_lin) = R (a_lin + omega x v_lin),   qacc_ang = a_ang,   qacc_j = a_j.

This is exact for the plan's finite-difference ``a_k``: the plan's equations hold at
``(q_k, v_k, a_k)`` in Pinocchio coordinates, ``qvel = A(q) v`` with ``A = blockdiag(R, I, I)``
and ``qacc = A a + Adot v``; generalized forces transform as ``tau_pin = A' tau_mj``, so the
residual vectors of both descriptions differ by ``A'`` only (a rotation of the 3 linear base
rows and a permutation of the joint rows): the norms reported below are coordinate-free.

Sole frames are taken from MuJoCo too: the model builder puts a sole box geom of half-height
``h`` on each foot with the sole frame's rotation and its centre at ``R_sole (0, 0, h)`` above
the sole frame origin, so ``p_sole = geom_xpos - geom_xmat[:, 2] h``, ``R_sole = geom_xmat``.
A saved wrench ``(f, tau)`` (sole frame, on the robot) is applied as the world force
``R_sole f`` and world moment ``R_sole tau`` at ``p_sole`` on the foot body.

Tolerance: the check passes when the largest base-row residual (3 force rows, N, and 3 moment
rows about the base origin, N m, taken as N) is at most ``tolerance * m g`` (default 1e-3, i.e.
0.1 % of the robot's weight). An impulse residual (N s, N m s) is divided by the plan's running
time step ``dt`` (the smallest ``dt_k > 0``) before the same comparison: an impulse error
``e`` is the momentum error a force error ``e / dt`` makes over one knot, i.e. impulses are
compared against ``m g dt``.
"""
from __future__ import annotations

import mujoco
import numpy as np

from .mapping import StateMap
from .mjcf import build_model

DEFAULT_TOLERANCE = 1e-3  # of the robot's weight m g, on the 6 base rows
NONFINITE = 1e300  # stands for a non-finite residual entry


def _pin_quat_rotation(q: np.ndarray) -> np.ndarray:
    return StateMap.base_rotation(q)


def _mujoco_for_check(robot, sim_cfg, mj=None):
    """(model, data, state map, sole geoms) of a model copy with contacts/constraints off."""
    if mj is None:
        cfg = dict(sim_cfg or {}, meshes=False)  # inertias only: meshes are visual
        mj = build_model(robot, cfg)
    model = mj.model.__copy__()
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT
                                  | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
                                  | mujoco.mjtDisableBit.mjDSBL_SPRING
                                  | mujoco.mjtDisableBit.mjDSBL_DAMPER)
    # mj_inverse in continuous time: qfrc_inverse = M qacc + bias
    model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    if np.any(model.dof_damping != 0) or np.any(model.jnt_stiffness != 0) \
            or np.any(model.dof_frictionloss != 0):
        raise ValueError("MuJoCo model has joint damping/stiffness/friction the plan does not "
                         "model")
    if np.any(model.body_gravcomp != 0) or model.opt.density != 0 or model.opt.viscosity != 0:
        raise ValueError("MuJoCo model has gravity compensation or fluid forces")
    return model, mujoco.MjData(model), StateMap(robot, model), dict(mj.sole_geoms)


def _sole_generalized_force(model, data, sole_geoms, arrays, k) -> np.ndarray:
    """(nv,) MuJoCo generalized force of the saved sole wrenches (or impulses) of knot ``k``.

    Every saved wrench is applied, whatever the contact flags say (they are checked apart).
    Needs ``mj_kinematics`` and ``mj_comPos`` done on ``data`` for ``q_k``.
    """
    out = np.zeros(model.nv)
    for side, gid in sole_geoms.items():
        key = f"wrench_{side}"
        if key not in arrays:
            continue
        wrench = np.asarray(arrays[key][k], float)
        rot = data.geom_xmat[gid].reshape(3, 3)
        point = data.geom_xpos[gid] - rot[:, 2] * model.geom_size[gid, 2]
        mujoco.mj_applyFT(model, data, rot @ wrench[:3], rot @ wrench[3:], point,
                          int(model.geom_bodyid[gid]), out)
    return out


def _wrench_without_contact(arrays, sides, N) -> list:
    """Knots where a foot's contact flag is False but its saved wrench is not zero."""
    bad = np.zeros(N, bool)
    for side in sides:
        flags, key = arrays.get(f"in_contact_{side}"), f"wrench_{side}"
        if flags is not None and key in arrays:
            bad |= ~np.asarray(flags, bool) & np.any(np.asarray(arrays[key]) != 0, axis=1)
    return [int(k) for k in np.flatnonzero(bad)]


def _rows(residual: np.ndarray, smap: StateMap, q: np.ndarray) -> tuple:
    """(base rows (6,) in Pinocchio coordinates, joint rows (nu,) in actuated order).

    Non-finite entries (a diverged plan) become ``NONFINITE`` (1e300), so that every maximum
    below sees them and the result stays JSON-compliant.
    """
    base = np.concatenate([_pin_quat_rotation(q).T @ residual[:3], residual[3:6]])
    joints = residual[smap.qvel_adr]
    return tuple(np.where(np.isfinite(x), x, NONFINITE) for x in (base, joints))


def newton_euler_residual(robot, arrays: dict, sim_cfg: dict | None = None, mj=None,
                          tolerance: float = DEFAULT_TOLERANCE) -> dict:
    """Residual of the plan's Newton-Euler equations recomputed with MuJoCo.

    ``robot``: the :class:`wbto.robots.Robot` the plan was solved for. ``arrays``: the solution
    npz as a dict, keys used ``t`` (N+1,) s, ``xs`` (N+1, nq+nv), ``us`` (N, nu) N m,
    ``wrench_left``/``wrench_right`` (N, 6) N, N m (N s, N m s at impulse knots) in the sole
    frames, optional ``in_contact_left``/``in_contact_right`` (N,) and ``knot_kind`` (N,)
    (without it, knots with ``dt = 0`` are impulses).
    ``sim_cfg``: ``configs/simulation.yaml`` mapping for :func:`build_model` (meshes are not
    loaded); ``mj``: an already built :class:`MujocoRobot` (not modified: a copy is used).

    Running knots: residual ``r = M qacc + c - S' u - sum J' w`` (nv,), N / N m. Impulse
    knots: ``r = M (qvel+ - qvel-) - sum J' Lambda`` (nv,), N s / N m s. Returned (JSON-ready)::

        weight_N                 m g (N), m and g of the MuJoCo model
        dt_s                     running time step used to scale impulses (s)
        tolerance                relative tolerance on the base rows
        running_knots, impulse_knots     number of knots checked of each kind
        base_force_max_N         max |r| over running knots, base force rows (N)
        base_moment_max_Nm       same, base moment rows (about the base origin, N m)
        base_residual_max        max of the two (N, N m)
        base_residual_relative   base_residual_max / (m g)
        base_worst_knot          knot index of base_residual_max (-1: no running knot)
        joint_residual_max_Nm    max |r| over running knots, joint rows (N m)
        joint_worst_knot         its knot index
        joint_residual_relative  max over running knots and joints of |r_j| / torque limit_j
                                 (reported only: the pass criterion is on the base rows)
        impulse_base_max_Ns      max |r| over impulse knots, base rows (N s, N m s)
        impulse_base_relative    impulse_base_max_Ns / (m g dt)
        impulse_worst_knot       its knot index (-1: no impulse knot)
        impulse_joint_max_Nms    max |r| over impulse knots, joint rows (N m s)
        worst_knot               knot of the largest relative base residual of either kind
        max_relative             that residual (base_residual_relative or impulse_base_relative)
        per_knot_relative        (N,) list: base residual of each knot relative to its scale
        wrench_without_contact_knots  knots with a nonzero saved wrench on a foot flagged out of
                                 contact (a data-format inconsistency, reported, not failed)
        nonfinite_knots          knots whose residual is not finite (counted as NONFINITE
                                 = 1e300: the check fails)
        passed                   max_relative <= tolerance
    """
    model, data, smap, soles = _mujoco_for_check(robot, sim_cfg, mj)
    nq = robot.model.nq
    t = np.asarray(arrays["t"], float)
    xs = np.asarray(arrays["xs"], float)
    us = np.asarray(arrays["us"], float)
    N = len(us)
    if xs.shape != (N + 1, nq + robot.model.nv) or t.shape != (N + 1,):
        raise ValueError(f"plan shapes t {t.shape}, xs {xs.shape}, us {us.shape} do not match "
                         f"the robot (nq={nq}, nv={robot.model.nv})")
    dts = np.diff(t)
    kinds = np.asarray(arrays.get("knot_kind", np.where(dts > 0, "contact", "impulse"))).astype(str)
    impulse = (kinds == "impulse") | (dts <= 0)
    mass = float(np.sum(model.body_mass))
    weight = mass * float(np.linalg.norm(model.opt.gravity))
    dt_ref = float(dts[dts > 0].min()) if np.any(dts > 0) else 1.0

    per_knot = np.zeros(N)
    base_abs = np.zeros(N)
    joint_abs = np.zeros(N)
    force_max = moment_max = joint_max = imp_base = imp_joint = 0.0
    joint_worst = -1
    joint_rel = 0.0
    nonfinite = []
    limits = np.maximum(np.asarray(robot.torque_limits, float), 1e-12)
    for k in range(N):
        q, v = xs[k, :nq], xs[k, nq:]
        v_next = xs[k + 1, nq:]
        qpos, qvel = smap.to_mujoco(q, v)
        data.qpos[:], data.qvel[:] = qpos, qvel
        if impulse[k]:
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_crb(model, data)  # qM with armature
            dqvel = smap.qvel(q, v_next) - qvel
            lhs = np.zeros(model.nv)
            mujoco.mj_mulM(model, data, lhs, dqvel)
            r = lhs - _sole_generalized_force(model, data, soles, arrays, k)
            nonfinite += [k] if not np.all(np.isfinite(r)) else []
            base, joints = _rows(r, smap, q)
            b = float(np.abs(base).max())
            imp_base = max(imp_base, b)
            imp_joint = max(imp_joint, float(np.abs(joints).max(initial=0.0)))
            base_abs[k] = b
            per_knot[k] = b / (weight * dt_ref)
            continue
        a = (v_next - v) / dts[k]
        qacc = np.zeros(model.nv)
        qacc[:3] = _pin_quat_rotation(q) @ (a[:3] + np.cross(v[3:6], v[:3]))
        qacc[3:6] = a[3:6]
        qacc[smap.qvel_adr] = a[6:]
        data.qacc[:] = qacc
        mujoco.mj_inverse(model, data)  # kinematics at q_k included
        rhs = smap.joint_torques_to_mujoco(us[k]) + _sole_generalized_force(
            model, data, soles, arrays, k)
        r = data.qfrc_inverse - rhs
        nonfinite += [k] if not np.all(np.isfinite(r)) else []
        base, joints = _rows(r, smap, q)
        force_max = max(force_max, float(np.abs(base[:3]).max()))
        moment_max = max(moment_max, float(np.abs(base[3:]).max()))
        joint_abs[k] = float(np.abs(joints).max(initial=0.0))
        joint_rel = max(joint_rel, float(np.max(np.abs(joints) / limits, initial=0.0)))
        if joint_abs[k] >= joint_max:
            joint_max, joint_worst = joint_abs[k], k
        base_abs[k] = float(np.abs(base).max())
        per_knot[k] = base_abs[k] / weight

    running = np.flatnonzero(~impulse)
    impulses = np.flatnonzero(impulse)
    base_worst = int(running[np.argmax(base_abs[running])]) if len(running) else -1
    imp_worst = int(impulses[np.argmax(base_abs[impulses])]) if len(impulses) else -1
    worst = int(np.argmax(per_knot)) if N else -1
    base_max = max(force_max, moment_max)
    max_rel = float(per_knot.max(initial=0.0))
    return {
        "weight_N": weight,
        "dt_s": dt_ref,
        "tolerance": float(tolerance),
        "running_knots": int(len(running)),
        "impulse_knots": int(len(impulses)),
        "base_force_max_N": force_max,
        "base_moment_max_Nm": moment_max,
        "base_residual_max": base_max,
        "base_residual_relative": base_max / weight,
        "base_worst_knot": base_worst,
        "joint_residual_max_Nm": joint_max,
        "joint_worst_knot": int(joint_worst),
        "joint_residual_relative": joint_rel,
        "impulse_base_max_Ns": imp_base,
        "impulse_base_relative": imp_base / (weight * dt_ref),
        "impulse_worst_knot": imp_worst,
        "impulse_joint_max_Nms": imp_joint,
        "worst_knot": worst,
        "max_relative": max_rel,
        "per_knot_relative": [float(x) for x in per_knot],
        "wrench_without_contact_knots": _wrench_without_contact(arrays, soles, N),
        "nonfinite_knots": nonfinite,
        "passed": bool(max_rel <= tolerance),
    }
