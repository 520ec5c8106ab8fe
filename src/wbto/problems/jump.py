"""Problem builder of the jumps (thesis chapter 5): experiment config -> problem description.

The description is a JSON-serialisable dict (see docs/data-format.md): phases with their knots,
the contacts of each knot and every term with its weight and bounds. :mod:`wbto.problems.build`
turns it back into solver stages.

Phases come from the config in order (for example initial, descent, take_off: double support;
flight: no contact; touchdown: impulse; recovery: double support). In flight, each sole tracks a
piecewise-linear reference from its take-off placement through the apex (mid-way, ``height``
above the ground) to its landing placement (``length`` ahead); at the touchdown impulse the sole
is pulled onto its landing placement. Every knot regularises the posture towards the nominal
pose and the torques towards the quasi-static standing torques; the terminal cost pulls the
state to the nominal pose shifted by ``length``. In contact knots the friction pyramid and CoP
rectangle of each sole are penalised outside their bounds (mode ``penalty``) or become hard
constraints (mode ``constrained``, issue 3).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robots import Robot


def state_weights(robot: Robot, w: dict) -> np.ndarray:
    """(ndx,) per-component weights of a state residual from a ``*_weights`` config block."""
    nu = robot.nu
    return np.concatenate([[w["base_position"]] * 3, [w["base_orientation"]] * 3,
                           [w["joint_position"]] * nu, [w["base_velocity"]] * 6,
                           [w["joint_velocity"]] * nu]).astype(float)


def quasi_static_torques(robot: Robot, q: np.ndarray, feet) -> np.ndarray:
    """(nu,) minimum-norm torques and sole wrenches that hold ``q`` at rest: S'u + J'f = g(q)."""
    model = robot.model
    data = model.createData()
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = [pin.getFrameJacobian(model, data, robot.feet[f].frame_id, pin.ReferenceFrame.LOCAL)
         for f in feet]
    S = np.zeros((model.nv, robot.nu))
    S[6:] = np.eye(robot.nu)
    A = np.hstack([S] + [j.T for j in J])
    sol = np.linalg.lstsq(A, g, rcond=None)[0]
    return sol[:robot.nu]


def _se3_dict(M: pin.SE3) -> dict:
    return {"translation": M.translation.tolist(), "rotation": M.rotation.tolist()}


def _state_term(name, x_ref, weights, weight):
    return {"name": name, "role": "cost", "weight": float(weight),
            "residual": {"type": "state", "reference": list(map(float, x_ref))},
            "activation": {"type": "weighted_quadratic", "weights": list(map(float, weights))}}


def _control_term(u_ref, weight):
    return {"name": "torque", "role": "cost", "weight": float(weight),
            "residual": {"type": "control", "reference": list(map(float, u_ref))},
            "activation": {"type": "weighted_quadratic", "weights": [1.0] * len(u_ref)}}


def _placement_term(name, foot, frame, M: pin.SE3, weight):
    return {"name": name, "role": "cost", "weight": float(weight),
            "residual": {"type": "frame_placement", "foot": foot, "frame": frame,
                         **_se3_dict(M)},
            "activation": {"type": "weighted_quadratic", "weights": [1.0] * 6}}


def stability_terms(robot: Robot, exp: dict, feet, weights: dict, impulse=False) -> list:
    """Friction-pyramid and CoP terms of the soles in contact (role ``penalty``). At an impact
    knot they act on the contact impulses (N s), with a zero minimal normal impulse."""
    terms = []
    fmin = 0.0 if impulse else float(exp.get("min_normal_force", 0.0))
    frac = float(exp.get("cop_fraction", 1.0))
    for foot in feet:
        spec = robot.feet[foot]
        if "friction" in exp["stability"]:
            terms.append({
                "name": f"friction_{foot}", "role": "penalty", "kind": "friction",
                "weight": float(weights["friction_penalty"]),
                "residual": {"type": "friction", "foot": foot, "mu": robot.friction_coefficient},
                "activation": {"type": "quadratic_barrier", "lower": [None] * 5,
                               "upper": [0.0, 0.0, 0.0, 0.0, -fmin]}})
        if "cop" in exp["stability"]:
            terms.append({
                "name": f"cop_{foot}", "role": "penalty", "kind": "cop",
                "weight": float(weights["cop_penalty"]),
                "residual": {"type": "cop", "foot": foot,
                             "half_length": 0.5 * frac * spec.length,
                             "half_width": 0.5 * frac * spec.width},
                "activation": {"type": "quadratic_barrier", "lower": [None] * 4,
                               "upper": [0.0] * 4}})
    return terms


def joint_limit_terms(robot: Robot, exp: dict, weights: dict) -> list:
    """Joint position / velocity bounds of the URDF when the experiment applies them (role
    ``penalty``: quadratic outside the bounds in mode penalty, hard in mode constrained)."""
    terms = []
    applied = exp.get("applied_limits", [])
    if "joint_position" in applied:
        lo, hi = robot.position_limits
        terms.append({"name": "joint_position_limits", "role": "penalty", "kind": "joint_position",
                      "weight": float(weights["joint_limit_penalty"]),
                      "residual": {"type": "joint_position"},
                      "activation": {"type": "quadratic_barrier", "lower": lo.tolist(),
                                     "upper": hi.tolist()}})
    if "joint_velocity" in applied:
        vmax = robot.velocity_limits
        terms.append({"name": "joint_velocity_limits", "role": "penalty", "kind": "joint_velocity",
                      "weight": float(weights["joint_limit_penalty"]),
                      "residual": {"type": "joint_velocity"},
                      "activation": {"type": "quadratic_barrier", "lower": (-vmax).tolist(),
                                     "upper": vmax.tolist()}})
    return terms


def piecewise_linear(start, apex, end, s: float) -> np.ndarray:
    """Point at fraction ``s`` in [0, 1] of the path start -> apex (s = 0.5) -> end."""
    if s <= 0.5:
        return start + (apex - start) * (s / 0.5)
    return apex + (end - apex) * ((s - 0.5) / 0.5)


def build_jump(robot: Robot, exp: dict) -> dict:
    """Description (phases, knots, terms) of a jump experiment on ``robot``."""
    model, dt = robot.model, float(exp["dt"])
    weights = exp["weights"]
    length, height = float(exp["jump"]["length"]), float(exp["jump"]["height"])
    x0 = robot.x_nominal
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.q_nominal)
    start = {f: pin.SE3(data.oMf[robot.feet[f].frame_id]) for f in robot.feet}
    land = {f: pin.SE3(M.rotation, M.translation + np.array([length, 0.0, 0.0]))
            for f, M in start.items()}
    u_static = quasi_static_torques(robot, robot.q_nominal, list(robot.feet))
    w_posture = state_weights(robot, exp["posture_weights"])
    x_target = x0.copy()
    x_target[0] += length
    feet_names = sorted(robot.feet)

    phases, knots = [], []
    landed = False
    for phase in exp["phases"]:
        contacts = sorted(phase["contacts"])
        first = len(knots)
        if phase.get("impulse", False):
            terms = [_state_term("posture", x0, w_posture, weights["touchdown_posture"])]
            terms += [_placement_term(f"foot_{f}", f, robot.feet[f].frame, land[f],
                                      weights["foot_tracking"]) for f in contacts]
            terms += stability_terms(robot, exp, contacts, weights, impulse=True)
            knots.append({"kind": "impulse", "phase": phase["name"], "dt": 0.0,
                          "contacts": contacts, "placements": {f: _se3_dict(land[f])
                                                               for f in contacts},
                          "terms": terms})
            landed = True
        else:
            n = int(round(float(phase["duration"]) / dt))
            if n < 1 or abs(n * dt - float(phase["duration"])) > 1e-9:
                raise ValueError(f"phases.{phase['name']}.duration: {phase['duration']} is not a "
                                 f"positive multiple of dt = {dt}")
            swing = [f for f in feet_names if f not in contacts]
            ref = land if landed else start
            for i in range(n):
                terms = [_state_term("posture", x0, w_posture, weights["posture"]),
                         _control_term(u_static, weights["torque"])]
                s = i / n
                for f in swing:
                    apex = 0.5 * (start[f].translation + land[f].translation)
                    apex[2] += height
                    p = piecewise_linear(start[f].translation, apex, land[f].translation, s)
                    terms.append(_placement_term(f"foot_{f}", f, robot.feet[f].frame,
                                                 pin.SE3(start[f].rotation, p),
                                                 weights["foot_tracking"]))
                terms += stability_terms(robot, exp, contacts, weights)
                terms += joint_limit_terms(robot, exp, weights)
                knots.append({"kind": "contact", "phase": phase["name"], "dt": dt,
                              "contacts": contacts,
                              "placements": {f: _se3_dict(ref[f]) for f in contacts},
                              "terms": terms})
        phases.append({"name": phase["name"], "first_knot": first,
                       "knots": len(knots) - first, "contacts": contacts,
                       "impulse": bool(phase.get("impulse", False))})
    terminal = {"kind": "terminal", "terms": [
        _state_term("terminal_posture", x_target, state_weights(robot, exp["terminal_weights"]),
                    weights["terminal"])]}
    return {"x0": x0.tolist(), "dt": dt, "phases": phases, "knots": knots, "terminal": terminal,
            # quasi-static torques in support; zero in flight, where free fall needs no
            # internal torque to keep the posture
            "initial_guess": {"us": [(u_static if k["contacts"] else 0.0 * u_static).tolist()
                                     for k in knots if k["kind"] == "contact"]},
            "torque_bounds": {"lower": (-robot.torque_limits).tolist(),
                              "upper": robot.torque_limits.tolist()},
            "baumgarte": {"alpha": float(exp["baumgarte"]["alpha"]),
                          "beta": float(exp["baumgarte"]["beta"])},
            "restitution": float(exp.get("restitution", 0.0))}
