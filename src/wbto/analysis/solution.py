"""Quantities computed from a solved trajectory: wrenches, CoP, CoM, limits and violations.

Every physical claim in the results is computed here from the saved states and torques.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..residuals import center_of_pressure, cop_matrix, friction_matrix


def stage_wrenches(problem, xs, us, feet: dict) -> dict:
    """Per foot: (N, 6) wrenches (impulses at impact knots), (N,) contact flags, (N, 2) CoP."""
    N = problem.horizon
    out = {f: {"wrench": np.zeros((N, 6)), "contact": np.zeros(N, bool),
               "cop": np.full((N, 2), np.nan)} for f in feet}
    for k, stage in enumerate(problem.stages):
        data = stage.create_data()
        stage.calc(data, xs[k], us[k])
        forces = data.dyn.impulses if stage.kind == "impulse" else data.dyn.forces
        for foot, spec in feet.items():
            if spec.frame_id in stage.contact_frames:
                i = stage.contact_frames.index(spec.frame_id)
                w = np.array(forces[6 * i:6 * i + 6])
                out[foot]["wrench"][k] = w
                out[foot]["contact"][k] = True
                if w[2] > 1e-9:
                    out[foot]["cop"][k] = center_of_pressure(w)
    return out


def kinematics(robot, xs) -> dict:
    """(N+1, 3) CoM and sole positions of each foot."""
    model = robot.model
    data = model.createData()
    com, feet = [], {f: [] for f in robot.feet}
    for x in xs:
        q = x[:model.nq]
        com.append(pin.centerOfMass(model, data, q).copy())
        pin.framesForwardKinematics(model, data, q)
        for f, spec in robot.feet.items():
            feet[f].append(data.oMf[spec.frame_id].translation.copy())
    return {"com": np.array(com), **{f"foot_{f}": np.array(v) for f, v in feet.items()}}


def limit_excess(robot, xs, us) -> dict:
    """The robot's limits evaluated on the solution: per kind the largest excess (SI units) and
    the number of joints that exceed their limit."""
    nq = robot.model.nq
    X = np.array(xs)
    q, v = X[:, 7:nq], X[:, nq + 6:]
    U = np.array([u for u in us if len(u)])
    lo, hi = robot.position_limits
    kinds = {
        "joint_position": np.maximum(q - hi, 0) + np.maximum(lo - q, 0),
        "joint_velocity": np.maximum(np.abs(v) - robot.velocity_limits, 0),
        "torque": np.maximum(np.abs(U) - robot.torque_limits, 0),
    }
    out = {}
    for kind, excess in kinds.items():
        per_joint = excess.max(axis=0) if excess.size else np.zeros(robot.nu)
        out[kind] = {"max": float(per_joint.max()), "joints": int(np.sum(per_joint > 1e-9)),
                     "exceeding": [robot.actuated_joints[i] for i in np.flatnonzero(per_joint > 1e-9)]}
    return out


def stability_violation(wrenches: dict, robot, cop_fraction: float, min_normal_force: float,
                        knot_kinds) -> dict:
    """Largest violation of the contact-stability conditions over the contact knots of all feet,
    from the saved wrenches (impulses at impact knots, where ``f_min`` is 0).

    ``friction`` (N): largest row of the friction pyramid ``|f_x| - mu f_z``, ``|f_y| - mu f_z``
    and of unilaterality ``f_min - f_z``. ``cop`` (N m): largest row of the 4x6 CoP form
    ``A_cop w <= 0`` (chapter 3); ``cop_distance`` (m): how far the CoP lies outside the sole.
    """
    mu = robot.friction_coefficient
    fric = cop = dist = 0.0
    for foot, w in wrenches.items():
        spec = robot.feet[foot]
        X, Y = 0.5 * cop_fraction * spec.length, 0.5 * cop_fraction * spec.width
        A_fric, A_cop = friction_matrix(mu), cop_matrix(X, Y)
        for k in np.flatnonzero(w["contact"]):
            f = w["wrench"][k]
            fmin = 0.0 if knot_kinds[k] == "impulse" else min_normal_force
            rows = A_fric @ f
            rows[4] += fmin
            fric = max(fric, float(rows.max()))
            cop = max(cop, float((A_cop @ f).max()))
            if f[2] > 1e-9:
                p = center_of_pressure(f)
                dist = max(dist, abs(p[0]) - X, abs(p[1]) - Y)
    return {"friction": max(fric, 0.0), "cop": max(cop, 0.0), "cop_distance": float(max(dist, 0.0))}
