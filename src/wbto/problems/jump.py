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

import numpy as np
import pinocchio as pin

from ..robots import Robot
from .terms import (control_term, dynamics_settings, joint_limit_terms, piecewise_linear,
                    placement_term, quasi_static_torques, se3_dict, stability_terms, state_term,
                    state_weights, task_terms, terminal_knot)

GRAVITY = 9.81


def flight_knots(height: float, dt: float) -> int:
    """The thesis's flight length: ``round(2 sqrt(2 h / g) / dt)`` knots."""
    return int(round(2.0 * np.sqrt(2.0 * height / GRAVITY) / dt))


def phase_knots(phase: dict, dt: float, height: float) -> int:
    """Number of knots of a phase with a duration (``ballistic``: the flight of ``height``)."""
    if phase["duration"] == "ballistic":
        return flight_knots(height, dt)
    n = int(round(float(phase["duration"]) / dt))
    if n < 1 or abs(n * dt - float(phase["duration"])) > 1e-9:
        raise ValueError(f"phases.{phase['name']}.duration: {phase['duration']} is not a "
                         f"positive multiple of dt = {dt}")
    return n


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
            terms = [state_term("posture", x0,
                                 state_weights(robot, exp["touchdown_weights"]),
                                 weights["touchdown_posture"])]
            # thesis: translation only (1e8); mode constrained: the whole placement, r = 0
            terms += [placement_term(f"touchdown_{f}", f, robot.feet[f].frame, land[f],
                                      weights["touchdown_placement"],
                                      weights=(1.0, 1.0, 1.0, 0.0, 0.0, 0.0), role="penalty",
                                      kind="touchdown", equality=True) for f in contacts]
            terms += stability_terms(robot, exp, contacts, weights, impulse=True)
            knots.append({"kind": "impulse", "phase": phase["name"], "dt": 0.0,
                          "contacts": contacts, "placements": {f: se3_dict(land[f])
                                                               for f in contacts},
                          "terms": terms})
            landed = True
        else:
            n = phase_knots(phase, dt, height)
            swing = [f for f in feet_names if f not in contacts]
            ref = land if landed else start
            tasks = phase.get("tasks", [])
            for i in range(n):
                terms = [state_term("posture", x0, w_posture, weights["posture"]),
                         control_term(u_static, weights["torque"])]
                s = i / n  # the landing placement is reached at the touchdown knot (s = 1)
                for f in swing:
                    apex = 0.5 * (start[f].translation + land[f].translation)
                    apex[2] += height
                    p = piecewise_linear(start[f].translation, apex, land[f].translation, s)
                    terms.append(placement_term(f"foot_{f}", f, robot.feet[f].frame,
                                                 pin.SE3(start[f].rotation, p),
                                                 weights["foot_tracking"]))
                terms += task_terms(robot, tasks, contacts, targets, weights, robot.nu)
                terms += stability_terms(robot, exp, contacts, weights)
                terms += joint_limit_terms(robot, exp, weights)
                knots.append({"kind": "contact", "phase": phase["name"], "dt": dt,
                              "contacts": contacts,
                              "placements": {f: se3_dict(ref[f]) for f in contacts},
                              "terms": terms})
        phases.append({"name": phase["name"], "first_knot": first,
                       "knots": len(knots) - first, "contacts": contacts,
                       "impulse": bool(phase.get("impulse", False)),
                       "tasks": list(phase.get("tasks", []))})
    terminal = terminal_knot(robot, exp, x_target)
    flight = [p for p in phases if not p["contacts"]]
    return {"x0": x0.tolist(), "dt": dt, "phases": phases, "knots": knots, "terminal": terminal,
            # quasi-static torques in support; zero in flight, where free fall needs no
            # internal torque to keep the posture
            "initial_guess": {"us": [(u_static if k["contacts"] else 0.0 * u_static).tolist()
                                     for k in knots if k["kind"] == "contact"]},
            **dynamics_settings(robot, exp),
            "task": {"kind": "jump", "length": length, "height": height,
                     "flight_time": float(sum(p["knots"] for p in flight) * dt),
                     "landing": {f: se3_dict(M) for f, M in land.items()},
                     "com_target": targets["com"].tolist()}}
