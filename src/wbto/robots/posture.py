"""A standing posture computed by inverse kinematics: both soles flat on the ground.

``nominal.standing`` of a robot config (configs/robots/*.yaml) asks for it::

    nominal:
      base_position: [0, 0, 0.7]       # base placement (the base orientation is the identity)
      joints: {...}                    # initial guess of the solved joints, angles of the others
      standing:
        joints: {regex: [...]}         # the joints the solve moves (names, regex, glob)
        base_height: 0.70              # either: the base height (m), fixed
        knee_bend: {joints: [...], angle: 0.4}   # or: these joints fixed at angle (rad), the
                                                 # base height solved
        tolerance: 1.0e-10             # largest residual component accepted (m, rad)
        max_iterations: 50

The residual of each sole frame is ``(log3(R), p - p_target)`` (6): rotation the identity
(z the world's vertical, x the world's x: flat and pointing forward), height 0, and its
horizontal position as in the initial guess (the feet stay below the hips). It is solved by
Gauss-Newton (minimum-norm least-squares steps, step halving while the residual norm does not
decrease) on the tangent space of the configuration (:func:`pinocchio.integrate`), with the
analytic Jacobians of Pinocchio: deterministic, the same posture on every run.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

#: components of one sole's residual: rotation (3), position (3)
_RESIDUAL_SIZE = 6
#: index of the base height in the free-flyer's tangent vector (base frame = world at identity)
_BASE_HEIGHT_V = 2
#: step halving of the line search
_STEP_SHRINK = 0.5


class PostureError(ValueError):
    """The standing posture cannot be found; ``key`` names the config key."""

    def __init__(self, message: str, key: str):
        super().__init__(message)
        self.key = key


def _sole_ids(model: pin.Model, robot_cfg: dict) -> list:
    return [model.getFrameId(spec["frame"]) for spec in robot_cfg["feet"].values()]


def sole_residual(model: pin.Model, data: pin.Data, q: np.ndarray, frame_ids: list,
                  targets: np.ndarray) -> tuple:
    """(residual (6 k,), Jacobian (6 k, nv)) of the soles ``frame_ids`` at ``q``: per sole
    ``log3(R)`` and ``p - targets[i]`` (targets (k, 3) world positions)."""
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    res = np.zeros(_RESIDUAL_SIZE * len(frame_ids))
    jac = np.zeros((_RESIDUAL_SIZE * len(frame_ids), model.nv))
    for i, fid in enumerate(frame_ids):
        placement = data.oMf[fid]
        rows = slice(_RESIDUAL_SIZE * i, _RESIDUAL_SIZE * (i + 1))
        j_world = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        rotation = placement.rotation
        res[rows] = np.concatenate([pin.log3(rotation), placement.translation - targets[i]])
        jac[rows.start:rows.start + 3] = pin.Jlog3(rotation) @ rotation.T @ j_world[3:]
        jac[rows.start + 3:rows.stop] = j_world[:3]
    return res, jac


def standing_posture(model: pin.Model, robot_cfg: dict, q0: np.ndarray) -> np.ndarray:
    """(nq,) the posture of ``nominal.standing`` (see the module docstring), starting at ``q0``.

    Raises :class:`PostureError` naming the key when the solve does not reach the tolerance or
    the posture breaks a joint's position limits."""
    from .loader import match_joints

    name = robot_cfg.get("name", "robot")
    spec = robot_cfg["nominal"]["standing"]
    key = "nominal.standing"
    q = np.array(q0, dtype=float)
    solved = match_joints(model, spec["joints"], f"{key}.joints", name)
    columns = [model.joints[model.getJointId(j)].idx_v for j in solved]
    if "base_height" in spec:
        q[_BASE_HEIGHT_V] = float(spec["base_height"])
    else:
        bend = spec["knee_bend"]
        bent = match_joints(model, bend["joints"], f"{key}.knee_bend.joints", name)
        for joint in bent:
            q[model.joints[model.getJointId(joint)].idx_q] = float(bend["angle"])
        columns = [c for j, c in zip(solved, columns) if j not in bent]
        columns = [_BASE_HEIGHT_V] + columns
    frame_ids = _sole_ids(model, robot_cfg)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    targets = np.array([[data.oMf[f].translation[0], data.oMf[f].translation[1], 0.0]
                        for f in frame_ids])
    tolerance = float(spec["tolerance"])
    res, jac = sole_residual(model, data, q, frame_ids, targets)
    for _ in range(int(spec["max_iterations"])):
        if np.max(np.abs(res)) <= tolerance:
            break
        step = np.zeros(model.nv)
        step[columns] = -np.linalg.lstsq(jac[:, columns], res, rcond=None)[0]
        alpha, norm = 1.0, np.linalg.norm(res)
        while True:
            trial = pin.integrate(model, q, alpha * step)
            trial_res, trial_jac = sole_residual(model, data, trial, frame_ids, targets)
            if np.linalg.norm(trial_res) < norm or alpha < np.finfo(float).eps:
                break
            alpha *= _STEP_SHRINK
        q, res, jac = trial, trial_res, trial_jac
    worst = float(np.max(np.abs(res)))
    if worst > tolerance:
        raise PostureError(f"{name}: {key}: no posture with both soles flat on the ground "
                           f"(largest residual {worst:.3g} > tolerance {tolerance:g} after "
                           f"{spec['max_iterations']} iterations); change base_height / "
                           f"knee_bend or the initial guess nominal.joints", key)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    for joint in solved:
        i = model.joints[model.getJointId(joint)].idx_q
        if not lower[i] <= q[i] <= upper[i]:
            raise PostureError(f"{name}: {key}: the standing posture puts {joint} at "
                               f"{q[i]:.4f} rad, outside its limits [{lower[i]:.4f}, "
                               f"{upper[i]:.4f}]; change base_height / knee_bend", key)
    return q
