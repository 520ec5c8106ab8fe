"""Squat builder (the thesis's hardware experiment, chapter 6): CoM down and back up.

A squat config (``configs/experiments/squats.yaml``, block ``squat``): ``depth`` (m, CoM
descent), ``count`` (squats, each its own problem, solved in sequence from the previous final
state as :mod:`wbto.pipeline.sequence` solves ``segments``) and ``timing`` (s, multiples of
``dt``): ``squat`` (the CoM reference goes down piecewise linearly to ``depth`` below the
nominal CoM at half the phase and back up) and ``hold`` (the CoM reference held at the nominal
CoM). Both feet stay in contact at their nominal placements throughout.

Terms of every running knot, as in the walks: posture regularisation towards the nominal
posture, torque regularisation towards the quasi-static standing torques, CoM tracking
(x, y, z; weight ``com``), the friction pyramid / CoP rectangle of both soles and the joint
position / velocity bounds. Terminal of each squat: the nominal posture and the rest of the
base and the joints off the legs (:func:`.terms.terminal_knot`).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robots import Robot
from .terms import (contact_hold_terms, control_term, dynamics_settings, joint_limit_terms,
                    quasi_static_torques, se3_dict, stability_terms, state_term, state_weights, term, terminal_knot)

#: timings of ``squat.timing`` (s), in phase order
TIMINGS = ("squat", "hold")


class SquatError(ValueError):
    """A squat config that cannot be built; ``key`` names the config key."""

    def __init__(self, key: str, value, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"squat.{key}: {value!r}: {allowed}")


def knots_of(seconds: float, dt: float, key: str) -> int:
    n = int(round(float(seconds) / dt))
    if n < 1 or abs(n * dt - float(seconds)) > 1e-9:
        raise SquatError(key, seconds, f"must be a positive multiple of dt = {dt} (s)")
    return n


def com_profile(s: float, depth: float) -> float:
    """CoM height offset (m, <= 0) at fraction ``s`` in [0, 1] of the squat phase: piecewise
    linear from 0 to ``-depth`` at ``s = 0.5`` and back to 0."""
    return -depth * (1.0 - abs(2.0 * s - 1.0))


def build_squat(robot: Robot, exp: dict) -> dict:
    """Description (phases, knots, segments, terms) of a squat experiment on ``robot``."""
    model, dt = robot.model, float(exp["dt"])
    squat, weights = exp["squat"], exp["weights"]
    depth, count = float(squat["depth"]), int(squat.get("count", 1))
    n = {k: knots_of(squat["timing"][k], dt, f"timing.{k}") for k in TIMINGS}
    if n["squat"] < 2:
        raise SquatError("timing.squat", squat["timing"]["squat"], "needs at least 2 knots")
    data = model.createData()
    pin.centerOfMass(model, data, robot.q_nominal)
    com0 = np.array(data.com[0])
    if not 0.0 < depth < 0.8 * com0[2]:
        raise SquatError("depth", depth, f"must lie in (0, {0.8 * com0[2]:.3f}) m (0.8 x the "
                         f"nominal CoM height of {robot.name})")
    feet = sorted(robot.feet)
    pin.framesForwardKinematics(model, data, robot.q_nominal)
    placements = {f: data.oMf[robot.feet[f].frame_id].copy() for f in feet}
    w_posture = state_weights(robot, exp["posture_weights"])
    u_stand = quasi_static_torques(robot, robot.q_nominal, feet)
    x_ref = robot.x_nominal

    knots, phases, segments = [], [], []
    for j in range(count):
        seg_first = len(knots)
        for name, knots_in, offset in ((f"squat{j + 1}", n["squat"],
                                        lambda i: com_profile((i + 1) / n["squat"], depth)),
                                       (f"hold{j + 1}", n["hold"], lambda i: 0.0)):
            first = len(knots)
            for i in range(knots_in):
                c = com0 + np.array([0.0, 0.0, offset(i)])
                terms = [state_term("posture", x_ref, w_posture, weights["posture"]),
                         control_term(u_stand, weights["torque"]),
                         term("com", {"type": "com_position", "reference": c.tolist()},
                              [1.0] * 3, weights["com"])]
                terms += stability_terms(robot, exp, feet, weights)
                terms += contact_hold_terms(robot, exp, placements, weights)
                terms += joint_limit_terms(robot, exp, weights)
                knots.append({"kind": "contact", "phase": name, "dt": dt, "contacts": feet,
                              "placements": {f: se3_dict(placements[f]) for f in feet},
                              "terms": terms})
            phases.append({"name": name, "first_knot": first, "knots": knots_in,
                           "contacts": feet, "impulse": False, "tasks": []})
        segments.append({"name": f"squat{j + 1}", "first_knot": seg_first,
                         "knots": len(knots) - seg_first, "x0": x_ref.tolist(),
                         "terminal": terminal_knot(robot, exp, x_ref)})
    out = {"x0": x_ref.tolist(), "dt": dt, "phases": phases, "knots": knots,
           "terminal": segments[-1]["terminal"],
           "initial_guess": {"us": [u_stand.tolist() for _ in knots]},
           **dynamics_settings(robot, exp),
           "task": {"kind": "squat", "depth": depth, "count": count,
                    "com_nominal": com0.tolist(),
                    "squats": [{"name": s["name"], "first_knot": s["first_knot"],
                                "knots": s["knots"], "squat_knots": n["squat"]}
                               for s in segments],
                    "duration_s": float(len(knots) * dt)}}
    if count > 1:
        out["segments"] = segments
    return out
