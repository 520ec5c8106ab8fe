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
from .terms import (contact_hold_terms, control_term, dynamics_settings, joint_limit_terms,
                    piecewise_linear, placement_term, quasi_static_torques, se3_dict,
                    stability_terms, state_term, state_weights, task_terms, terminal_knot,
                    refined_steps, touchdown_components)
from .walk import swing_reference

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


def knot_steps(exp: dict, phases: list, index: int, n: int) -> list:
    """[(i, sub, s, parts)] of the ``n`` knots of the running phase ``phases[index]``: part
    ``sub`` of knot ``i``, at the phase fraction ``s``, one of ``parts`` knots of ``dt / parts``. With
    ``contact_refinement: {knots: K, split: P}`` (wbto) the first ``K`` knots of a contact phase
    after a touchdown impulse and the last ``K`` of one before a take-off (the next phase has
    fewer feet in contact) are each split into ``P`` knots: the symplectic Euler step moves a
    sole in contact by ``dt^2 Jdot v`` per knot, largest where the legs move fast with the soles
    on the ground (measured: 0.8 mm in the first 10 ms knot after a jump's touchdown, 0.19 mm in
    ten 1 ms knots, docs/jumps.md). Otherwise every knot is whole: ``[(i, 0, i / n, 1)]``."""
    phase = phases[index]
    after_touchdown = index > 0 and bool(phases[index - 1].get("impulse", False))
    nxt = phases[index + 1] if index + 1 < len(phases) else None
    takeoff = (nxt is not None and not nxt.get("impulse", False)
               and len(nxt["contacts"]) < len(phase["contacts"]))
    return refined_steps(exp, n, after_touchdown, takeoff)


def swing_placement(start: pin.SE3, land: pin.SE3, height: float, s: float,
                    profile: str) -> pin.SE3:
    """Reference of a swing sole at fraction ``s`` of the flight: ``linear`` (the thesis's
    piecewise-linear path through the apex half-way, ``height`` above the ground) or ``smooth``
    (:func:`wbto.problems.walk.swing_reference`: the same height, horizontal progress with zero
    speed at take-off and touchdown, so that the sole rises before it moves forward)."""
    if profile == "smooth":
        return swing_reference(start, land, height, s, "smooth")
    apex = 0.5 * (start.translation + land.translation)
    apex[2] += height
    return pin.SE3(start.rotation, piecewise_linear(start.translation, apex, land.translation, s))


def apex_term(robot: Robot, foot: str, start: pin.SE3, height: float, bounds, middle: bool,
              weights: dict) -> dict:
    """The height of a swing sole above its take-off height as a row (``jump.apex_bounds`` =
    ``[lower, upper]``, fractions of ``height``): at most ``upper * height`` at every flight
    knot, at least ``lower * height`` at the flight's ``middle`` knot (no lower bound at the
    others: the first flight knot holds the sole where the ground phase left it, which the
    thesis's Baumgarte gains let drift below the take-off height; role ``penalty``,
    kind ``apex``: hard in mode constrained; weight ``weights.apex_penalty`` in mode penalty, 0
    from a sweep's ``apex`` limit). A plan within these rows has its apex within the bounds of
    the task check."""
    low = float(bounds[0]) * height if middle else None
    residual = {"type": "frame_translation", "foot": foot, "frame": robot.feet[foot].frame,
                "reference": [0.0, 0.0, float(start.translation[2])]}
    return {"name": f"apex_{foot}", "role": "penalty", "kind": "apex",
            "weight": float(weights["apex_penalty"]), "residual": residual,
            "activation": {"type": "quadratic_barrier", "lower": [None, None, low],
                           "upper": [None, None, float(bounds[1]) * height]}}


def obstacle_boxes(exp: dict, start: dict, count: int, length: float) -> list:
    """One box of ``obstacles.size`` per jump, centred half-way between the take-off and the
    landing soles (their midpoint), standing on the ground: ``[{name, center, size}]`` (m)."""
    size = [float(v) for v in exp["obstacles"]["size"]]
    mid = np.mean([M.translation for M in start.values()], axis=0)
    return [{"name": f"box{j + 1}",
             "center": [float(mid[0] + (j + 0.5) * length), float(mid[1]), 0.5 * size[2]],
             "size": size} for j in range(count)]


def sole_box_distance(M: pin.SE3, length: float, width: float, box: dict) -> float:
    """Signed distance (m) between the sole rectangle ``length`` x ``width`` at placement ``M``
    (its axis-aligned bounding box: conservative for a turned sole) and an axis-aligned box
    ``{center, size}`` on the ground; negative when the rectangle is inside the box (the depth
    below its top)."""
    corners = np.array([[sx * 0.5 * length, sy * 0.5 * width, 0.0]
                        for sx in (-1, 1) for sy in (-1, 1)]) @ M.rotation.T + M.translation
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    c, h = np.array(box["center"], float), 0.5 * np.array(box["size"], float)
    gap = np.maximum(np.maximum(c - h - hi, lo - (c + h)), 0.0)
    if np.all(gap[:2] == 0.0) and lo[2] < c[2] + h[2]:
        return float(lo[2] - (c[2] + h[2]))
    return float(np.linalg.norm(gap))


def check_clearance(robot: Robot, exp: dict, references: list, boxes: list) -> dict:
    """Smallest distance (m) of the swing-sole references (``[(jump, foot, SE3)]``) to the boxes;
    raises ``ValueError`` naming ``obstacles.clearance`` when it is below that value."""
    need = float(exp["obstacles"]["clearance"])
    worst = (np.inf, None, None)
    for j, foot, M in references:
        spec = robot.feet[foot]
        for box in boxes:
            d = sole_box_distance(M, spec.length, spec.width, box)
            if d < worst[0]:
                worst = (d, j, box["name"])
    if worst[0] < need:
        raise ValueError(
            f"obstacles.clearance: the swing-sole reference of jump {worst[1] + 1} comes "
            f"{worst[0]:.3f} m from {worst[2]} (negative: through it), less than the required "
            f"{need:g} m; raise jump.height, lower obstacles.size[2] or use "
            f"jump.swing_profile: smooth (now {exp['jump'].get('swing_profile', 'linear')})")
    return {"min_distance_m": float(worst[0]), "jump": int(worst[1] + 1), "box": worst[2],
            "required_m": need}


def build_jump(robot: Robot, exp: dict) -> dict:
    """Description (phases, knots, terms) of a jump experiment on ``robot``.

    With ``jump.count`` > 1 the jumps follow each other, jump ``j`` from the landing placement of
    jump ``j - 1``; the description then lists them as ``segments`` (first knot, knots, the
    nominal start state ``x0`` and the terminal entry of each), which the solve stage solves in
    order, each from the previous final state (:mod:`wbto.pipeline.sequence`); phase names get
    the prefix ``jump{j}_``. With ``obstacles`` a box stands half-way in each jump (``scene``)
    and the swing-sole references must clear it (:func:`check_clearance`)."""
    model, dt = robot.model, float(exp["dt"])
    weights = exp["weights"]
    length, height = float(exp["jump"]["length"]), float(exp["jump"]["height"])
    count = int(exp["jump"].get("count", 1))
    profile = exp["jump"].get("swing_profile", "linear")
    x_nominal = robot.x_nominal
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.q_nominal)
    origin = {f: pin.SE3(data.oMf[robot.feet[f].frame_id]) for f in robot.feet}
    com0 = pin.centerOfMass(model, data, robot.q_nominal)
    u_static = quasi_static_torques(robot, robot.q_nominal, list(robot.feet))
    w_posture = state_weights(robot, exp["posture_weights"])
    feet_names = sorted(robot.feet)
    apex_bounds = exp["jump"].get("apex_bounds")
    if apex_bounds is not None and not apex_bounds[0] < apex_bounds[1]:
        raise ValueError(f"jump.apex_bounds: lower must be below upper (now {apex_bounds})")

    def moved(placements, distance):
        return {f: pin.SE3(M.rotation, M.translation + np.array([distance, 0.0, 0.0]))
                for f, M in placements.items()}

    def shifted_state(distance):
        x = x_nominal.copy()
        x[0] += distance
        return x

    phases, knots, segments, references = [], [], [], []
    for j in range(count):
        start, land = moved(origin, j * length), moved(origin, (j + 1) * length)
        x0, x_target = shifted_state(j * length), shifted_state((j + 1) * length)
        targets = {"x": x_target, "land": land,
                   "com": com0 + np.array([(j + 1) * length, 0.0, 0.0])}
        prefix = f"jump{j + 1}_" if count > 1 else ""
        seg_first = len(knots)
        landed = False
        for index, phase in enumerate(exp["phases"]):
            contacts = sorted(phase["contacts"])
            first = len(knots)
            if phase.get("impulse", False):
                terms = [state_term("posture", x0,
                                    state_weights(robot, exp["touchdown_weights"]),
                                    weights["touchdown_posture"])]
                # thesis: translation only (1e8); mode constrained: the whole placement, r = 0
                terms += [placement_term(f"touchdown_{f}", f, robot.feet[f].frame, land[f],
                                          weights["touchdown_placement"],
                                          weights=touchdown_components(exp),
                                          role="penalty", kind="touchdown", equality=True)
                          for f in contacts]
                terms += stability_terms(robot, exp, contacts, weights, impulse=True)
                # the sole where it lands, the first state of its contact (contact_hold)
                terms += contact_hold_terms(robot, exp, {f: land[f] for f in contacts}, weights)
                # the joint limits on the state before the impact too (the flight's last knot
                # constrains the state it starts from, not the one it ends in): without them a
                # plan within every row reached the touchdown 6.6 rad/s beyond a velocity limit
                terms += joint_limit_terms(robot, exp, weights)
                knots.append({"kind": "impulse", "phase": prefix + phase["name"], "dt": 0.0,
                              "contacts": contacts, "placements": {f: se3_dict(land[f])
                                                                   for f in contacts},
                              "terms": terms})
                landed = True
            else:
                n = phase_knots(phase, dt, height)
                swing = [f for f in feet_names if f not in contacts]
                ref = land if landed else start
                tasks = phase.get("tasks", [])
                for i, sub, s, parts in knot_steps(exp, exp["phases"], index, n):
                    terms = [state_term("posture", x0, w_posture, weights["posture"]),
                             control_term(u_static, weights["torque"])]
                    # s: the landing placement is reached at the touchdown knot (s = 1)
                    for f in swing:
                        M = swing_placement(start[f], land[f], height, s, profile)
                        references.append((j, f, M))
                        terms.append(placement_term(f"foot_{f}", f, robot.feet[f].frame, M,
                                                     weights["foot_tracking"]))
                        if apex_bounds is not None:
                            terms.append(apex_term(robot, f, start[f], height, apex_bounds,
                                                   i == n // 2 and sub == 0, weights))
                    terms += task_terms(robot, tasks, contacts, targets, weights, robot.nu)
                    terms += stability_terms(robot, exp, contacts, weights)
                    terms += contact_hold_terms(robot, exp, {f: ref[f] for f in contacts},
                                                weights)
                    terms += joint_limit_terms(robot, exp, weights)
                    knots.append({"kind": "contact", "phase": prefix + phase["name"],
                                  "dt": dt / parts, "contacts": contacts,
                                  "placements": {f: se3_dict(ref[f]) for f in contacts},
                                  "terms": terms})
            phases.append({"name": prefix + phase["name"], "first_knot": first,
                           "knots": len(knots) - first, "contacts": contacts,
                           "impulse": bool(phase.get("impulse", False)),
                           "tasks": list(phase.get("tasks", []))})
        segments.append({"name": f"jump{j + 1}", "first_knot": seg_first,
                         "knots": len(knots) - seg_first, "x0": x0.tolist(),
                         "terminal": terminal_knot(robot, exp, x_target)})
    land = moved(origin, count * length)
    flight = [p for p in phases if not p["contacts"]]
    out = {"x0": x_nominal.tolist(), "dt": dt, "phases": phases, "knots": knots,
           "terminal": segments[-1]["terminal"],
           # quasi-static torques in support; zero in flight, where free fall needs no
           # internal torque to keep the posture
           "initial_guess": {"us": [(u_static if k["contacts"] else 0.0 * u_static).tolist()
                                    for k in knots if k["kind"] == "contact"]},
           **dynamics_settings(robot, exp),
           "task": {"kind": "jump", "length": length, "height": height,
                    "flight_time": float(sum(p["knots"] for p in flight) * dt),
                    "landing": {f: se3_dict(M) for f, M in land.items()},
                    "com_target": (com0 + np.array([count * length, 0.0, 0.0])).tolist()}}
    if count > 1:
        out["segments"] = segments
        out["task"]["count"] = count
        out["task"]["landings"] = [{f: se3_dict(M) for f, M in
                                    moved(origin, (j + 1) * length).items()}
                                   for j in range(count)]
    if exp.get("obstacles"):
        boxes = obstacle_boxes(exp, origin, count, length)
        out["scene"] = {"boxes": boxes}
        out["task"]["reference_clearance"] = check_clearance(robot, exp, references, boxes)
    return out
