"""Terms shared by the problem builders (jumps, walks): JSON descriptions of residuals with
their weight, activation and, for the terms that mode ``constrained`` makes hard, their set.

A term is ``{"name", "role", "weight", "residual", "activation"[, "kind", "set"]}`` (see
docs/data-format.md); ``role`` ``cost`` stays a cost in both modes, ``penalty`` is a cost in mode
penalty and a hard constraint (residual + set, or the bounds of its quadratic barrier) in mode
constrained.
"""
from __future__ import annotations

import re

import numpy as np
import pinocchio as pin

from ..robots import Robot


def state_weights(robot: Robot, w: dict) -> np.ndarray:
    """(ndx,) per-component weights of a state residual from a ``*_weights`` config block.

    ``group_overrides`` maps names of the robot config's ``joint_groups`` (e.g. ``torso``) to the
    joint-position weight of their joints, so an experiment need not know joint names;
    ``joint_overrides`` maps regular expressions (``re.fullmatch`` on the joint name) to it. The
    first match wins, ``joint_overrides`` before ``group_overrides``. Raises ValueError for a
    group the robot does not define."""
    nu = robot.nu
    patterns = list((w.get("joint_overrides") or {}).items())
    for group, value in (w.get("group_overrides") or {}).items():
        if group not in robot.joint_groups:
            raise ValueError(f"group_overrides.{group}: robot '{robot.name}' has no joint group "
                             f"'{group}' (joint_groups: {sorted(robot.joint_groups) or 'none'})")
        patterns.append((robot.joint_groups[group], value))
    joints = np.full(nu, float(w["joint_position"]))
    for i, name in enumerate(robot.actuated_joints):
        for pattern, value in patterns:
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


def se3_dict(M: pin.SE3) -> dict:
    return {"translation": M.translation.tolist(), "rotation": M.rotation.tolist()}


def quadratic(weights) -> dict:
    return {"type": "weighted_quadratic", "weights": [float(w) for w in weights]}


def term(name, residual, weights, weight, role="cost", kind=None, equality=False) -> dict:
    term = {"name": name, "role": role, "weight": float(weight), "residual": residual,
            "activation": quadratic(weights)}
    if kind:
        term["kind"] = kind
    if equality:  # the set of the hard constraint (mode constrained): r = 0
        term["set"] = {"lower": [0.0] * len(weights), "upper": [0.0] * len(weights)}
    return term


def state_term(name, x_ref, weights, weight):
    return term(name, {"type": "state", "reference": list(map(float, x_ref))}, weights, weight)


def control_term(u_ref, weight):
    return term("torque", {"type": "control", "reference": list(map(float, u_ref))},
                 [1.0] * len(u_ref), weight)


def placement_residual(foot, frame, M: pin.SE3) -> dict:
    return {"type": "frame_placement", "foot": foot, "frame": frame, **se3_dict(M)}


def placement_term(name, foot, frame, M: pin.SE3, weight, weights=(1.0,) * 6, **kw):
    return term(name, placement_residual(foot, frame, M), weights, weight, **kw)


def stability_terms(robot: Robot, exp: dict, feet, weights: dict, impulse=False) -> list:
    """Friction-pyramid and CoP terms of the soles in contact (role ``penalty``). At an impact
    knot they act on the contact impulses (N s), with a zero minimal normal impulse."""
    terms = []
    fmin = 0.0 if impulse else float(exp.get("min_normal_force", 0.0))
    frac = float(exp.get("cop_fraction", 1.0))
    if impulse:  # the CoP region of the touchdown impulses (default: that of the forces)
        frac = float(exp.get("impulse_cop_fraction", frac))
    for foot in feet:
        spec = robot.feet[foot]
        if "friction" in exp["stability"]:
            terms.append({
                "name": f"friction_{foot}", "role": "penalty", "kind": "friction",
                "weight": float(weights["friction_penalty"]),
                "residual": {"type": "friction", "foot": foot, "mu": robot.friction_coefficient},
                "activation": {"type": "quadratic_barrier", "lower": [None] * 5,
                               "upper": [0.0, 0.0, 0.0, 0.0, -fmin]}})
        if "yaw" in exp["stability"]:  # the yaw moment of a flat sole (wbto, docs/jumps.md)
            terms.append({
                "name": f"yaw_{foot}", "role": "penalty", "kind": "yaw",
                "weight": float(weights["yaw_penalty"]),
                "residual": {"type": "yaw", "foot": foot, "mu": robot.friction_coefficient,
                             "half_length": 0.5 * spec.length, "half_width": 0.5 * spec.width},
                "activation": {"type": "quadratic_barrier", "lower": [None] * 8,
                               "upper": [0.0] * 8}})
        if "cop" in exp["stability"]:
            # impulse_cop_penalty (wbto): an impulse is a force x dt, so the same weight acts
            # dt^2 weaker on its rows (measured: a 0.6 N s touchdown impulse of a static
            # walk with its CoP 6 mm outside the sole at cop_penalty 1e4, docs/walks.md)
            weight = weights.get("impulse_cop_penalty", weights["cop_penalty"]) if impulse \
                else weights["cop_penalty"]
            terms.append({
                "name": f"cop_{foot}", "role": "penalty", "kind": "cop",
                "weight": float(weight),
                "residual": {"type": "cop", "foot": foot,
                             "half_length": 0.5 * frac * spec.length,
                             "half_width": 0.5 * frac * spec.width},
                "activation": {"type": "quadratic_barrier", "lower": [None] * 4,
                               "upper": [0.0] * 4}})
    return terms


def refined_steps(exp: dict, n: int, after_touchdown: bool, before_takeoff: bool) -> list:
    """[(i, sub, s, parts)] of a running phase of ``n`` knots: part ``sub`` of knot ``i``, at
    the phase fraction ``s``, one of ``parts`` knots of ``dt / parts``. With
    ``contact_refinement: {knots: K, split: P}`` (wbto) the first ``K`` knots of a phase that
    follows a touchdown impulse (``after_touchdown``) and the last ``K`` of one before the
    contacts change, a foot leaving the ground or landing (``before_takeoff``), are each split
    into ``P`` knots (before the change the last ``take_off_knots``, default ``K``); otherwise
    every knot is whole, ``[(i, 0, i / n, 1)]``."""
    refine = exp.get("contact_refinement") or {}
    K, P = int(refine.get("knots", 0)), int(refine.get("split", 1))
    T = int(refine.get("take_off_knots", K))
    steps = []
    for i in range(n):
        parts = P if (after_touchdown and i < K) or (before_takeoff and i >= n - T) else 1
        steps += [(i, sub, (i + sub / parts) / n, parts) for sub in range(parts)]
    return steps


def touchdown_components(exp: dict) -> tuple:
    """Activation weights of a touchdown placement term: the translation only (the thesis), or
    the whole placement with ``touchdown_orientation: true`` (wbto: a sole that lands turned is
    turned back by the Baumgarte position gain while it carries the robot, measured 0.27 deg in
    a static walk, docs/walks.md). Mode constrained makes the whole placement an equality
    either way."""
    return (1.0,) * 6 if exp.get("touchdown_orientation") else (1.0, 1.0, 1.0, 0.0, 0.0, 0.0)


def contact_hold_terms(robot: Robot, exp: dict, placements: dict, weights: dict) -> list:
    """With ``contact_hold`` (wbto): per sole in contact a band on its placement error against
    the contact's reference placement (``placements``: foot -> pin.SE3), ``|r_t| <=
    translation`` (m) and ``|r_r| <= rotation_deg`` for ``r = log6(M_ref^-1 M)`` (role
    ``penalty``: a quadratic barrier of weight ``contact_hold_penalty`` in mode penalty, hard
    rows in mode constrained). The rigid-contact dynamics hold the sole's acceleration, not its
    position: the symplectic Euler step moves a sole in contact by ``dt^2 Jdot v`` (measured:
    0.8 mm in the first knot after a jump's touchdown, whatever the Baumgarte gains,
    docs/jumps.md). The band makes the plan keep that drift within it."""
    hold = exp.get("contact_hold")
    if not hold:
        return []
    band = [float(hold["translation"])] * 3 + [float(np.radians(hold["rotation_deg"]))] * 3
    return [{"name": f"hold_{f}", "role": "penalty", "kind": "contact_hold",
             "weight": float(weights["contact_hold_penalty"]),
             "residual": placement_residual(f, robot.feet[f].frame, M),
             "activation": {"type": "quadratic_barrier", "lower": [-b for b in band],
                            "upper": band}}
            for f, M in sorted(placements.items())]


def joint_limit_terms(robot: Robot, exp: dict, weights: dict) -> list:
    """Joint position / velocity bounds of the robot when the experiment applies them (role
    ``penalty``: quadratic outside the bounds in mode penalty, hard in mode constrained)."""
    terms = []
    applied = exp.get("applied_limits", [])
    if "joint_position" in applied:
        lo, hi = robot.position_limits
        # joint_position_penalty (wbto): the position range's own weight, e.g. in the jumps,
        # whose sweeps add the velocity limits with joint_limit_penalty 0 (wbto.pipeline.sweep)
        weight = weights.get("joint_position_penalty", weights.get("joint_limit_penalty"))
        terms.append({"name": "joint_position_limits", "role": "penalty", "kind": "joint_position",
                      "weight": float(weight),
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


def task_terms(robot: Robot, tasks, contacts, targets: dict, weights: dict, nu: int) -> list:
    """Terms of a phase's ``tasks`` (see the module docstring)."""
    terms = []
    if "com" in tasks:
        terms.append(term("com", {"type": "com_position", "reference": targets["com"].tolist()},
                           [1.0] * 3, weights["com"]))
    if "feet" in tasks:
        terms += [placement_term(f"feet_{f}", f, robot.feet[f].frame, targets["land"][f],
                                  weights["feet_placement"]) for f in contacts]
    if "joint_posture" in tasks:
        w = np.zeros(2 * robot.model.nv)
        w[6:robot.model.nv] = 1.0
        terms.append(state_term("joint_posture", targets["x"], w, weights["joint_posture"]))
    if "rest" in tasks:
        terms.append(term("rest_velocity", {"type": "velocity",
                                             "indices": list(range(robot.model.nv))},
                           [1.0] * robot.model.nv, weights["rest_velocity"]))
        A = np.eye(6)[list(REST_WRENCH_ROWS)]
        terms += [term(f"rest_wrench_{f}", {"type": "wrench_linear", "foot": f,
                                             "matrix": A.tolist()},
                        [1.0] * A.shape[0], weights["rest_wrench"]) for f in contacts]
    return terms


def terminal_knot(robot: Robot, exp: dict, x_target) -> dict:
    """The terminal entry of a description: state cost towards ``x_target`` (``terminal``
    weight, ``terminal_weights``) and the rest of the base and of every joint off the support
    legs (role ``penalty``: an equality in mode constrained), and the joint limits the
    experiment applies (every knot's state is within them, the last one included). With
    ``terminal_leg_speed`` (rad/s), the support legs' joint speeds are a band row of kind
    ``rest`` too (``|v_i| <= terminal_leg_speed``): the base and the other joints at rest stop
    the legs only away from a stretched knee, where the legs can still move with the soles
    still (measured: a vertical jump's plan ended within every row with its knees moving at
    1.1 rad/s, docs/sweeps.md)."""
    weights = exp["weights"]
    rest_rows = free_velocity_indices(robot)
    speed = exp.get("terminal_leg_speed")
    legs = [i for i in range(6, robot.model.nv) if i not in rest_rows]
    band = [] if speed is None or not legs else [{
        "name": "terminal_leg_rest", "role": "penalty", "kind": "rest",
        "weight": float(weights["terminal_velocity"]),
        "residual": {"type": "velocity", "indices": legs},
        "activation": {"type": "quadratic_barrier", "lower": [-float(speed)] * len(legs),
                       "upper": [float(speed)] * len(legs)}}]
    return {"kind": "terminal", "terms": [
        state_term("terminal_posture", x_target, state_weights(robot, exp["terminal_weights"]),
                   weights["terminal"]),
        term("terminal_rest", {"type": "velocity", "indices": rest_rows}, [1.0] * len(rest_rows),
             weights["terminal_velocity"], role="penalty", kind="rest", equality=True)]
        + band + joint_limit_terms(robot, exp, weights)}


def dynamics_settings(robot: Robot, exp: dict) -> dict:
    """The description keys every builder shares: torque bounds, Baumgarte gains, restitution."""
    return {"torque_bounds": {"lower": (-robot.torque_limits).tolist(),
                              "upper": robot.torque_limits.tolist()},
            "baumgarte": {"alpha": float(exp["baumgarte"]["alpha"]),
                          "beta": float(exp["baumgarte"]["beta"]),
                          # wbto: the gains the penalty solve steps through first (solve stage)
                          **({"continuation": [float(a) for a in
                                               exp["baumgarte"]["continuation"]]}
                             if exp["baumgarte"].get("continuation") else {})},
            "restitution": float(exp.get("restitution", 0.0))}

