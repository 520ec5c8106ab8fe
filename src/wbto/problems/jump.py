"""Problem builder of the jumps (thesis chapter 5): experiment config -> problem description.

The description is a JSON-serialisable dict (see docs/data-format.md): phases with their knots,
the contacts of each knot and every term with its weight, activation and (for the terms that
mode ``constrained`` makes hard) its set. :mod:`wbto.problems.build` turns it back into solver
stages.

The thesis's jump (its published settings, ``configs/experiments/jump_*.yaml``): a double-support
phase in which the solver shapes descent and take-off, a flight phase whose knot count follows
the ballistic time of the apex height (``duration: ballistic``: ``round(2 sqrt(2 h / g) / dt)``),
the touchdown impulse, and a recovery phase. ``wbto`` adds a final standing phase so that every
plan ends at rest. Terms:

- every running knot: posture regularisation towards the nominal state, torque regularisation
  towards the quasi-static standing torques, friction pyramid and CoP rectangle of each sole in
  contact (role ``penalty``: quadratic outside in mode penalty, hard in mode constrained);
- flight: each sole tracks a piecewise-linear reference from its take-off placement through the
  apex (half-way in time, ``height`` above the ground) to its landing placement (``length``
  ahead), reached at the touchdown knot;
- touchdown (impulse knot): the sole translation to the landing placement (penalty weight 1e8
  in the thesis; in mode constrained the whole placement, height, position and orientation, is
  an equality), friction and CoP of the impulses, state regularisation;
- phases with ``tasks``: ``com`` (CoM to the nominal CoM moved by ``length``), ``feet`` (sole
  placements at the landing placement), ``joint_posture`` (joint angles to the nominal ones),
  ``rest`` (velocities and tangential sole forces / moments to zero, so that the CoP moves to
  the sole centre and the motion ends at rest);
- terminal: state cost towards the nominal state moved by ``length`` and the velocities of the
  base and of every joint outside the support legs to zero (role ``penalty``: in mode
  constrained an equality, which with the rigid sole contacts stops every joint).
"""
from __future__ import annotations

import re

import numpy as np
import pinocchio as pin

from ..robots import Robot

GRAVITY = 9.81


def state_weights(robot: Robot, w: dict) -> np.ndarray:
    """(ndx,) per-component weights of a state residual from a ``*_weights`` config block.

    ``joint_overrides`` maps regular expressions (``re.fullmatch`` on the joint name) to the
    joint-position weight of the matching joints (first match wins), e.g. the torso's."""
    nu = robot.nu
    joints = np.full(nu, float(w["joint_position"]))
    for i, name in enumerate(robot.actuated_joints):
        for pattern, value in (w.get("joint_overrides") or {}).items():
            if re.fullmatch(pattern, name):
                joints[i] = float(value)
                break
    return np.concatenate([[w["base_position"]] * 3, [w["base_orientation"]] * 3, joints,
                           [w["base_velocity"]] * 6,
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


def free_velocity_indices(robot: Robot) -> list:
    """Velocity indices (into v, nv) of the base and of every joint that is not on the chain
    from the base to a sole frame: with both soles rigidly on the ground, these velocities at
    zero stop the whole robot (the leg joints then follow from the contact constraints)."""
    model = robot.model
    chain = set()
    for foot in robot.feet.values():
        for jid in model.supports[model.frames[foot.frame_id].parentJoint]:
            if jid > 1:
                chain.add(model.joints[jid].idx_v)
    return list(range(6)) + [i for i in range(6, model.nv) if i not in chain]


def flight_knots(height: float, dt: float) -> int:
    """The thesis's flight length: ``round(2 sqrt(2 h / g) / dt)`` knots."""
    return int(round(2.0 * np.sqrt(2.0 * height / GRAVITY) / dt))


def _se3_dict(M: pin.SE3) -> dict:
    return {"translation": M.translation.tolist(), "rotation": M.rotation.tolist()}


def _quadratic(weights) -> dict:
    return {"type": "weighted_quadratic", "weights": [float(w) for w in weights]}


def _term(name, residual, weights, weight, role="cost", kind=None, equality=False) -> dict:
    term = {"name": name, "role": role, "weight": float(weight), "residual": residual,
            "activation": _quadratic(weights)}
    if kind:
        term["kind"] = kind
    if equality:  # the set of the hard constraint (mode constrained): r = 0
        term["set"] = {"lower": [0.0] * len(weights), "upper": [0.0] * len(weights)}
    return term


def _state_term(name, x_ref, weights, weight):
    return _term(name, {"type": "state", "reference": list(map(float, x_ref))}, weights, weight)


def _control_term(u_ref, weight):
    return _term("torque", {"type": "control", "reference": list(map(float, u_ref))},
                 [1.0] * len(u_ref), weight)


def _placement_residual(foot, frame, M: pin.SE3) -> dict:
    return {"type": "frame_placement", "foot": foot, "frame": frame, **_se3_dict(M)}


def _placement_term(name, foot, frame, M: pin.SE3, weight, weights=(1.0,) * 6, **kw):
    return _term(name, _placement_residual(foot, frame, M), weights, weight, **kw)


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
    """Joint position / velocity bounds of the robot when the experiment applies them (role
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


#: rows of a sole wrench (f_x, f_y, f_z, tau_x, tau_y, tau_z) that vanish when a foot stands at
#: rest with its CoP at the sole centre: tangential forces and all three moments
REST_WRENCH_ROWS = (0, 1, 3, 4, 5)


def phase_knots(phase: dict, dt: float, height: float) -> int:
    """Number of knots of a phase with a duration (``ballistic``: the flight of ``height``)."""
    if phase["duration"] == "ballistic":
        return flight_knots(height, dt)
    n = int(round(float(phase["duration"]) / dt))
    if n < 1 or abs(n * dt - float(phase["duration"])) > 1e-9:
        raise ValueError(f"phases.{phase['name']}.duration: {phase['duration']} is not a "
                         f"positive multiple of dt = {dt}")
    return n


def _task_terms(robot: Robot, tasks, contacts, targets: dict, weights: dict, nu: int) -> list:
    """Terms of a phase's ``tasks`` (see the module docstring)."""
    terms = []
    if "com" in tasks:
        terms.append(_term("com", {"type": "com_position", "reference": targets["com"].tolist()},
                           [1.0] * 3, weights["com"]))
    if "feet" in tasks:
        terms += [_placement_term(f"feet_{f}", f, robot.feet[f].frame, targets["land"][f],
                                  weights["feet_placement"]) for f in contacts]
    if "joint_posture" in tasks:
        w = np.zeros(2 * robot.model.nv)
        w[6:robot.model.nv] = 1.0
        terms.append(_state_term("joint_posture", targets["x"], w, weights["joint_posture"]))
    if "rest" in tasks:
        terms.append(_term("rest_velocity", {"type": "velocity",
                                             "indices": list(range(robot.model.nv))},
                           [1.0] * robot.model.nv, weights["rest_velocity"]))
        A = np.eye(6)[list(REST_WRENCH_ROWS)]
        terms += [_term(f"rest_wrench_{f}", {"type": "wrench_linear", "foot": f,
                                             "matrix": A.tolist()},
                        [1.0] * A.shape[0], weights["rest_wrench"]) for f in contacts]
    return terms


def build_jump(robot: Robot, exp: dict) -> dict:
    """Description (phases, knots, terms) of a jump experiment on ``robot``."""
    model, dt = robot.model, float(exp["dt"])
    weights = exp["weights"]
    length, height = float(exp["jump"]["length"]), float(exp["jump"]["height"])
    x0 = robot.x_nominal
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.q_nominal)
    start = {f: pin.SE3(data.oMf[robot.feet[f].frame_id]) for f in robot.feet}
    shift = np.array([length, 0.0, 0.0])
    land = {f: pin.SE3(M.rotation, M.translation + shift) for f, M in start.items()}
    u_static = quasi_static_torques(robot, robot.q_nominal, list(robot.feet))
    w_posture = state_weights(robot, exp["posture_weights"])
    x_target = x0.copy()
    x_target[0] += length
    targets = {"x": x_target, "land": land,
               "com": pin.centerOfMass(model, data, robot.q_nominal) + shift}
    feet_names = sorted(robot.feet)

    phases, knots = [], []
    landed = False
    for phase in exp["phases"]:
        contacts = sorted(phase["contacts"])
        first = len(knots)
        if phase.get("impulse", False):
            terms = [_state_term("posture", x0,
                                 state_weights(robot, exp["touchdown_weights"]),
                                 weights["touchdown_posture"])]
            # thesis: translation only (1e8); mode constrained: the whole placement, r = 0
            terms += [_placement_term(f"touchdown_{f}", f, robot.feet[f].frame, land[f],
                                      weights["touchdown_placement"],
                                      weights=(1.0, 1.0, 1.0, 0.0, 0.0, 0.0), role="penalty",
                                      kind="touchdown", equality=True) for f in contacts]
            terms += stability_terms(robot, exp, contacts, weights, impulse=True)
            knots.append({"kind": "impulse", "phase": phase["name"], "dt": 0.0,
                          "contacts": contacts, "placements": {f: _se3_dict(land[f])
                                                               for f in contacts},
                          "terms": terms})
            landed = True
        else:
            n = phase_knots(phase, dt, height)
            swing = [f for f in feet_names if f not in contacts]
            ref = land if landed else start
            tasks = phase.get("tasks", [])
            for i in range(n):
                terms = [_state_term("posture", x0, w_posture, weights["posture"]),
                         _control_term(u_static, weights["torque"])]
                s = i / n  # the landing placement is reached at the touchdown knot (s = 1)
                for f in swing:
                    apex = 0.5 * (start[f].translation + land[f].translation)
                    apex[2] += height
                    p = piecewise_linear(start[f].translation, apex, land[f].translation, s)
                    terms.append(_placement_term(f"foot_{f}", f, robot.feet[f].frame,
                                                 pin.SE3(start[f].rotation, p),
                                                 weights["foot_tracking"]))
                terms += _task_terms(robot, tasks, contacts, targets, weights, robot.nu)
                terms += stability_terms(robot, exp, contacts, weights)
                terms += joint_limit_terms(robot, exp, weights)
                knots.append({"kind": "contact", "phase": phase["name"], "dt": dt,
                              "contacts": contacts,
                              "placements": {f: _se3_dict(ref[f]) for f in contacts},
                              "terms": terms})
        phases.append({"name": phase["name"], "first_knot": first,
                       "knots": len(knots) - first, "contacts": contacts,
                       "impulse": bool(phase.get("impulse", False)),
                       "tasks": list(phase.get("tasks", []))})
    rest_rows = free_velocity_indices(robot)
    terminal = {"kind": "terminal", "terms": [
        _state_term("terminal_posture", x_target, state_weights(robot, exp["terminal_weights"]),
                    weights["terminal"]),
        _term("terminal_rest", {"type": "velocity", "indices": rest_rows}, [1.0] * len(rest_rows),
              weights["terminal_velocity"], role="penalty", kind="rest", equality=True)]}
    flight = [p for p in phases if not p["contacts"]]
    return {"x0": x0.tolist(), "dt": dt, "phases": phases, "knots": knots, "terminal": terminal,
            # quasi-static torques in support; zero in flight, where free fall needs no
            # internal torque to keep the posture
            "initial_guess": {"us": [(u_static if k["contacts"] else 0.0 * u_static).tolist()
                                     for k in knots if k["kind"] == "contact"]},
            "torque_bounds": {"lower": (-robot.torque_limits).tolist(),
                              "upper": robot.torque_limits.tolist()},
            "baumgarte": {"alpha": float(exp["baumgarte"]["alpha"]),
                          "beta": float(exp["baumgarte"]["beta"])},
            "restitution": float(exp.get("restitution", 0.0)),
            "task": {"kind": "jump", "length": length, "height": height,
                     "flight_time": float(sum(p["knots"] for p in flight) * dt),
                     "landing": {f: _se3_dict(M) for f, M in land.items()},
                     "com_target": targets["com"].tolist()}}
