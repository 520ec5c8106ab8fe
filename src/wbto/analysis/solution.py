"""Quantities computed from a solved trajectory: wrenches, CoP, CoM, limits and violations.

Every physical claim in the results is computed here from the saved states and torques.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..residuals import center_of_pressure, cop_matrix, friction_matrix, yaw_matrix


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
                        knot_kinds, impulse_cop_fraction: float | None = None) -> dict:
    """Largest violation of the contact-stability conditions over the contact knots of all feet,
    from the saved wrenches (impulses at impact knots, where ``f_min`` is 0).

    ``friction`` (N): largest row of the friction pyramid ``|f_x| - mu f_z``, ``|f_y| - mu f_z``
    and of unilaterality ``f_min - f_z``. ``yaw`` (N m): largest row of the sole's yaw-moment
    bounds (:func:`wbto.residuals.yaw_matrix`, the whole sole). ``cop`` (N m): largest row of the 4x6 CoP form
    ``A_cop w <= 0`` (chapter 3) of the region ``cop_fraction`` of the sole
    (``impulse_cop_fraction`` at impulse knots, default the same); ``cop_distance`` (m): how far
    the CoP lies outside that region.
    """
    mu = robot.friction_coefficient
    fric = cop = dist = yaw = 0.0
    for foot, w in wrenches.items():
        spec = robot.feet[foot]
        A_yaw = yaw_matrix(mu, 0.5 * spec.length, 0.5 * spec.width)
        frac_impulse = cop_fraction if impulse_cop_fraction is None else impulse_cop_fraction
        A_fric = friction_matrix(mu)
        for k in np.flatnonzero(w["contact"]):
            f = w["wrench"][k]
            impulse = knot_kinds[k] == "impulse"
            frac = frac_impulse if impulse else cop_fraction
            X, Y = 0.5 * frac * spec.length, 0.5 * frac * spec.width
            A_cop = cop_matrix(X, Y)
            fmin = 0.0 if impulse else min_normal_force
            rows = A_fric @ f
            rows[4] += fmin
            fric = max(fric, float(rows.max()))
            cop = max(cop, float((A_cop @ f).max()))
            yaw = max(yaw, float((A_yaw @ f).max()))
            if f[2] > 1e-9:
                p = center_of_pressure(f)
                dist = max(dist, abs(p[0]) - X, abs(p[1]) - Y)
    return {"friction": max(fric, 0.0), "cop": max(cop, 0.0), "cop_distance": float(max(dist, 0.0)),
            "yaw": max(yaw, 0.0)}


def touchdown_report(robot, desc: dict, xs) -> list:
    """Per touchdown (impulse knot): per foot the sole's height above the ground (m), its
    horizontal placement error against the planned landing placement (m) and its orientation
    error (rad, angle of ``R_plan' R``), computed from the saved states."""
    model = robot.model
    data = model.createData()
    out = []
    for k, knot in enumerate(desc["knots"]):
        if knot["kind"] != "impulse":
            continue
        pin.framesForwardKinematics(model, data, np.asarray(xs[k])[:model.nq])
        feet = {}
        for foot, plan in knot["placements"].items():
            M = data.oMf[robot.feet[foot].frame_id]
            p_plan = np.array(plan["translation"], float)
            R_plan = np.array(plan["rotation"], float)
            feet[foot] = {
                "height_m": float(M.translation[2]),
                "placement_error_m": float(np.linalg.norm(M.translation[:2] - p_plan[:2])),
                "position_error_m": float(np.linalg.norm(M.translation - p_plan)),
                "orientation_error_rad": float(np.linalg.norm(pin.log3(R_plan.T @ M.rotation)))}
        out.append({"knot": k, "phase": knot["phase"], "feet": feet})
    return out


def final_state_report(robot, xs, wrenches: dict) -> dict:
    """Is the last knot a standing state? Largest |v| (m/s, rad/s), CoM offset from the centre
    of the soles in contact (m, horizontal), and per foot in contact at the last running knot the
    CoP (m, sole frame), its fraction of the half sole (``|p_x| / X``, ``|p_y| / Y``) and the
    tangential force (N)."""
    model = robot.model
    data = model.createData()
    x = np.asarray(xs[-1])
    q, v = x[:model.nq], x[model.nq:]
    com = pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    last = {f: w for f, w in wrenches.items() if w["contact"][-1]}
    centre = (np.mean([data.oMf[robot.feet[f].frame_id].translation for f in last], axis=0)
              if last else np.full(3, np.nan))
    feet = {}
    for foot, w in last.items():
        spec = robot.feet[foot]
        f = w["wrench"][-1]
        if f[2] <= 1e-9:  # no normal force: no CoP
            feet[foot] = {"cop_m": None, "cop_fraction": None, "normal_force_n": float(f[2]),
                          "tangential_force_n": float(np.hypot(f[0], f[1]))}
            continue
        cop = center_of_pressure(f)
        feet[foot] = {"cop_m": cop.tolist(),
                      "cop_fraction": [float(abs(cop[0]) / (0.5 * spec.length)),
                                       float(abs(cop[1]) / (0.5 * spec.width))],
                      "tangential_force_n": float(np.hypot(f[0], f[1])),
                      "normal_force_n": float(f[2])}
    inner = bool(feet) and all(ft["cop_fraction"] is not None and max(ft["cop_fraction"]) <= 0.5
                               for ft in feet.values())
    return {"max_abs_velocity": float(np.max(np.abs(v))),
            "max_base_velocity": float(np.max(np.abs(v[:6]))),
            "max_joint_velocity": float(np.max(np.abs(v[6:]))) if v.size > 6 else 0.0,
            "com_offset_m": (float(np.linalg.norm(com[:2] - centre[:2])) if last else None),
            "feet": feet, "cop_in_inner_half": inner}


AT_TORQUE_LIMIT = 0.99
"""A torque counts as at its limit from this fraction of the limit on (jump reports)."""


def jump_report(robot, desc: dict, arrays: dict, touchdown: list) -> dict:
    """Jump characteristics from the saved plan: flight time (s), apex height of the soles above
    the ground (m), landing error (m, largest horizontal placement error at a touchdown), peak
    summed vertical ground-reaction force (N and multiples of the weight, running knots only:
    forces, not impulses), per joint the time spent within 1 % of its torque limit (ms), and
    the joints whose velocity limit is exceeded with the largest excess (rad/s)."""
    task = desc["task"]
    kinds = np.asarray(arrays["knot_kind"])
    running = kinds != "impulse"
    dts = np.diff(np.asarray(arrays["t"], float))
    feet = [f for f in robot.feet]
    airborne = running & ~np.any([arrays[f"in_contact_{f}"] for f in feet], axis=0)
    fz = sum(np.asarray(arrays[f"wrench_{f}"])[:, 2] for f in feet)
    weight = robot.mass * 9.81
    peak = float(np.max(np.where(running, fz, 0.0)))
    us = np.asarray(arrays["us"])
    near = (np.abs(us) >= AT_TORQUE_LIMIT * robot.torque_limits[None, :]) & running[:, None]
    at_limit = {j: float(1e3 * dts[near[:, i]].sum()) for i, j in enumerate(robot.actuated_joints)
                if near[:, i].any()}
    v = np.asarray(arrays["xs"])[:, robot.model.nq + 6:]
    excess = np.max(np.abs(v) - robot.velocity_limits[None, :], axis=0)
    over = {j: float(e) for j, e in zip(robot.actuated_joints, excess) if e > 1e-9}
    apex = max(float(np.max(np.asarray(arrays[f"foot_{f}"])[:, 2])) for f in feet)
    landing = max((ft["placement_error_m"] for td in touchdown for ft in td["feet"].values()),
                  default=None)
    extra = {"jumps": per_jump(desc, arrays, feet)} if desc.get("segments") else {}
    return {**extra,
            "planned": {"length_m": task["length"], "height_m": task["height"],
                        "flight_time_s": task["flight_time"]},
            "flight_time_s": float(dts[airborne].sum()),
            "apex_height_m": apex,
            "landing_error_m": landing,
            "peak_vertical_grf_n": peak,
            "peak_vertical_grf_bw": peak / weight,
            "time_at_torque_limit_ms": at_limit,
            "velocity_limit_exceeded": over,
            "largest_velocity_excess": (max(over.items(), key=lambda kv: kv[1]) if over
                                        else None)}


def per_jump(desc: dict, arrays: dict, feet) -> list:
    """Per jump of a sequence (``segments``): the apex of the soles during its flight (m), the
    horizontal displacement of the soles (m, mean over the feet) from the jump's first knot to
    its touchdown knot and its flight time (s)."""
    out = []
    dts = np.diff(np.asarray(arrays["t"], float))
    for seg in desc["segments"]:
        first, last = int(seg["first_knot"]), int(seg["first_knot"]) + int(seg["knots"])
        phases = [p for p in desc["phases"] if first <= p["first_knot"] < last]
        flight = [k for p in phases if not p["contacts"]
                  for k in range(p["first_knot"], p["first_knot"] + p["knots"])]
        impacts = [p["first_knot"] for p in phases if p["impulse"]]
        entry = {"segment": seg["name"], "apex_height_m": None, "landing_displacement_m": None,
                 "flight_time_s": float(dts[flight].sum()) if flight else 0.0}
        if flight:
            entry["apex_height_m"] = max(float(np.max(np.asarray(arrays[f"foot_{f}"])
                                                      [flight[0]:flight[-1] + 2, 2]))
                                         for f in feet)
        if impacts:
            k = impacts[0]
            entry["landing_displacement_m"] = float(np.mean(
                [np.asarray(arrays[f"foot_{f}"])[k, 0] - np.asarray(arrays[f"foot_{f}"])[first, 0]
                 for f in feet]))
        out.append(entry)
    return out


def walk_report(robot, desc: dict, arrays: dict, touchdown: list) -> dict:
    """Gait characteristics from the saved plan (thesis chapter 4 tables): per step the swing
    foot, its step length (m, horizontal displacement of the sole from lift-off to touchdown),
    its apex (m, highest sole height during the step) and its single-support duration (s); the
    durations of single and double support (s), the total time (s), the CoM travel and the
    average forward CoM speed (m/s, CoM displacement along the travel direction / total time),
    the largest lateral CoM excursion (m, from the line joining the start and end stance
    midpoints), the peak summed vertical ground-reaction force (N and multiples of the weight,
    running knots only) and, over the landing soles, the largest touchdown height and position
    error (m, 3D distance to the planned footstep)."""
    task = desc["task"]
    kinds = np.asarray(arrays["knot_kind"])
    running = kinds != "impulse"
    t = np.asarray(arrays["t"], float)
    dts = np.diff(t)
    feet = sorted(robot.feet)
    contact = {f: np.asarray(arrays[f"in_contact_{f}"], bool) for f in feet}
    single = running & (np.sum([contact[f] for f in feet], axis=0) == 1)
    double = running & np.all([contact[f] for f in feet], axis=0)
    steps = []
    for fs in task["footsteps"]:
        foot, k_td = fs["foot"], fs["knot"]
        swing = [ph for ph in desc["phases"] if ph.get("swing") == foot
                 and ph["first_knot"] + ph["knots"] == k_td]
        k0 = swing[0]["first_knot"] if swing else k_td
        p = np.asarray(arrays[f"foot_{foot}"])
        steps.append({"foot": foot, "touchdown_knot": k_td,
                      "length_m": float(np.linalg.norm(p[k_td, :2] - p[k0, :2])),
                      "apex_m": float(np.max(p[k0:k_td + 1, 2])),
                      "single_support_s": float(dts[k0:k_td].sum())})
    com = np.asarray(arrays["com"])
    travel = np.array(task["travel_m"], float)
    direction = travel / np.linalg.norm(travel) if np.linalg.norm(travel) > 1e-9 else \
        np.array([1.0, 0.0])
    rel = com[:, :2] - com[0, :2]
    lateral = rel[:, 0] * -direction[1] + rel[:, 1] * direction[0]
    fz = sum(np.asarray(arrays[f"wrench_{f}"])[:, 2] for f in feet)
    peak = float(np.max(np.where(running, fz, 0.0)))
    total = float(t[-1] - t[0])
    forward = float((com[-1, :2] - com[0, :2]) @ direction)
    by_knot = {td["knot"]: td["feet"] for td in touchdown}
    landed = [by_knot[fs["knot"]][fs["foot"]] for fs in task["footsteps"]
              if fs["foot"] in by_knot.get(fs["knot"], {})]
    heights = [ft["height_m"] for ft in landed]
    errors = [ft["position_error_m"] for ft in landed]
    return {"planned": {"step_height_m": task["step_height"], "travel_m": task["travel_m"],
                        "steps": len(task["footsteps"]), "duration_s": task["duration_s"]},
            "steps": steps,
            "single_support_s": float(dts[single].sum()),
            "double_support_s": float(dts[double].sum()),
            "total_time_s": total,
            "com_travel_m": float(np.linalg.norm(com[-1, :2] - com[0, :2])),
            "average_forward_com_speed_mps": forward / total if total > 0 else None,
            "max_lateral_com_excursion_m": float(np.max(np.abs(lateral))),
            "peak_vertical_grf_n": peak,
            "peak_vertical_grf_bw": peak / (robot.mass * 9.81),
            "touchdown_height_max_m": max(heights, key=abs) if heights else None,
            "touchdown_placement_error_max_m": max(errors) if errors else None}


def squat_report(desc: dict, arrays: dict) -> dict:
    """Per squat of a squat plan (``task.squats``): the CoM descent reached (m, nominal CoM
    height minus the lowest CoM height of the squat phase), the CoM height offset at the end of
    its hold (m) and the CoM's horizontal travel from the nominal CoM (m, largest over the
    squat), from the saved CoM (``arrays["com"]``, (N+1, 3))."""
    task = desc["task"]
    com = np.asarray(arrays["com"], float)
    c0 = np.asarray(task["com_nominal"], float)
    out = []
    for sq in task["squats"]:
        first, n = int(sq["first_knot"]), int(sq["knots"])
        part = com[first:first + n + 1]
        down = com[first:first + int(sq["squat_knots"]) + 1]
        out.append({"segment": sq["name"], "depth_m": float(c0[2] - down[:, 2].min()),
                    "end_offset_m": float(part[-1, 2] - c0[2]),
                    "horizontal_travel_m": float(np.linalg.norm(part[:, :2] - c0[:2],
                                                                axis=1).max())})
    return {"planned_depth_m": float(task["depth"]), "squats": out}


SQUAT_DEPTH_RELATIVE_TOLERANCE = 0.15
"""Squats: the CoM descent of every squat within 15 % of ``squat.depth``. The reference is
piecewise linear (the thesis's), so its velocity jumps at the bottom and a CoM moved by finite
forces rounds that corner: measured 90-91 % of 0.15 m on both robots (docs/validation.md)."""
SQUAT_RETURN_TOLERANCE_M = 0.01
"""Squats: the CoM back within 1 cm of its nominal height at the end of every hold."""


APEX_RELATIVE_TOLERANCE = 0.20
"""Apex height of the soles: within 20 % of the requested ``jump.height``."""
LANDING_TOLERANCE_M = 0.01
"""Landing: horizontal displacement of the soles at the touchdown within 1 cm of
``jump.length``, and every sole within 1 cm (horizontal) of its planned landing placement."""
TOUCHDOWN_HEIGHT_TOLERANCE_M = 0.002
"""Touchdown: every sole within 2 mm of the ground at the impulse knot."""
FINAL_VELOCITY_TOLERANCE = 0.05
"""The plan ends at rest: largest |v| of the last state below 0.05 (m/s, rad/s)."""


WALK_TOUCHDOWN_HEIGHT_TOLERANCE_M = 1e-4
"""Walks: every landing sole within 0.1 mm of the ground at its touchdown knot."""
WALK_PLACEMENT_TOLERANCE_M = 1e-3
"""Walks: every landing sole within 1 mm (3D) of its footstep at its touchdown knot."""


#: solver statuses whose plan counts as solved: a KKT point, or the first gap-free plan within
#: every row where the solve was asked to stop there (``feasible_found``: a sweep point's
#: question is whether its rows can be met, wbto.solvers.sqp ``stop_when_feasible``)
SOLVED_STATUSES = ("converged", "feasible_found")


def _entry(measured, requested, tolerance, ok, unit=""):
    return {"measured": measured, "requested": requested, "tolerance": tolerance,
            "unit": unit, "ok": bool(ok)}


def _within(measured, requested, tolerance) -> bool:
    return measured is not None and bool(np.isfinite(measured)) and \
        abs(measured - requested) <= tolerance


def task_achievement(desc: dict, meta: dict, arrays: dict | None = None) -> tuple:
    """(``task_achieved``, ``task_errors``): what the plan achieves against what the config
    asked, from the reports already in the solution metadata ``meta`` (``status``,
    ``physics_check``, ``final_state``, ``touchdown``, ``jump``) and the saved sole positions.

    Every task: the solver converged (or, asked to, stopped at its first plan within every row:
    :data:`SOLVED_STATUSES`) and the physics check passed. Jumps (``task.kind ==
    "jump"``) also: the apex height of the soles (within :data:`APEX_RELATIVE_TOLERANCE` of
    ``jump.height``), the horizontal displacement of the soles at the first touchdown against
    ``jump.length`` and the largest placement error at a touchdown (both within
    :data:`LANDING_TOLERANCE_M`), the largest sole height at a touchdown
    (:data:`TOUCHDOWN_HEIGHT_TOLERANCE_M`) and the final rest (largest |v| below
    :data:`FINAL_VELOCITY_TOLERANCE`). Walks (``task.kind == "walk"``): the apex of every
    step's swing sole (within :data:`APEX_RELATIVE_TOLERANCE` of ``walk.step_height``), every
    landing sole on the ground (:data:`WALK_TOUCHDOWN_HEIGHT_TOLERANCE_M`) and on its footstep
    (:data:`WALK_PLACEMENT_TOLERANCE_M`), and the final rest. Squats (``task.kind ==
    "squat"``, ``meta["squat"]`` of :func:`squat_report`): every squat's CoM descent (within
    :data:`SQUAT_DEPTH_RELATIVE_TOLERANCE` of ``squat.depth``), the CoM back at its nominal height
    after every hold (:data:`SQUAT_RETURN_TOLERANCE_M`) and the final rest. With obstacles
    (``meta["obstacle_clearance"]``): no foot or shank geometry inside a box. Each entry of ``task_errors``: ``measured``,
    ``requested``, ``tolerance``, ``unit``, ``ok``; a value that is missing or not finite is not
    ``ok``. ``task_achieved`` is true when every entry is ``ok``."""
    errors = {"status": _entry(meta.get("status"), "converged", None,
                               meta.get("status") in SOLVED_STATUSES)}
    passed = (meta.get("physics_check") or {}).get("passed")
    errors["physics_check_passed"] = _entry(passed, True, None, passed is True)
    task = desc.get("task") or {}
    if task.get("kind") == "jump":
        jump = meta.get("jump") or {}
        height, length = float(task["height"]), float(task["length"])
        apex = jump.get("apex_height_m")
        if jump.get("jumps"):  # a sequence: the jump farthest from the request counts
            apexes = [j["apex_height_m"] for j in jump["jumps"]]
            apex = None if None in apexes else max(apexes, key=lambda a: abs(a - height))
        errors["apex_height_m"] = _entry(apex, height, APEX_RELATIVE_TOLERANCE * height,
                                         _within(apex, height, APEX_RELATIVE_TOLERANCE * height),
                                         "m")
        touchdown = meta.get("touchdown") or []
        disp = None
        if jump.get("jumps"):
            disps = [j["landing_displacement_m"] for j in jump["jumps"]]
            disp = None if None in disps else max(disps, key=lambda d: abs(d - length))
        elif touchdown and arrays is not None:
            k = touchdown[0]["knot"]
            feet = list(touchdown[0]["feet"])
            disp = float(np.mean([np.asarray(arrays[f"foot_{f}"])[k, 0]
                                  - np.asarray(arrays[f"foot_{f}"])[0, 0] for f in feet]))
        errors["landing_displacement_m"] = _entry(disp, length, LANDING_TOLERANCE_M,
                                                  _within(disp, length, LANDING_TOLERANCE_M),
                                                  "m")
        place = jump.get("landing_error_m")
        errors["landing_placement_error_m"] = _entry(place, 0.0, LANDING_TOLERANCE_M,
                                                     _within(place, 0.0, LANDING_TOLERANCE_M),
                                                     "m")
        heights = [ft["height_m"] for td in touchdown for ft in td["feet"].values()]
        td_h = max(heights, key=abs) if heights else None
        errors["touchdown_height_m"] = _entry(td_h, 0.0, TOUCHDOWN_HEIGHT_TOLERANCE_M,
                                              _within(td_h, 0.0, TOUCHDOWN_HEIGHT_TOLERANCE_M),
                                              "m")
    if task.get("kind") == "walk":
        walk = meta.get("walk") or {}
        height = float(task["step_height"])
        for i, step in enumerate(walk.get("steps") or [None] * len(task["footsteps"])):
            apex = None if step is None else step["apex_m"]
            errors[f"step{i + 1}_apex_height_m"] = _entry(
                apex, height, APEX_RELATIVE_TOLERANCE * height,
                _within(apex, height, APEX_RELATIVE_TOLERANCE * height), "m")
        td_h = walk.get("touchdown_height_max_m")
        errors["touchdown_height_m"] = _entry(
            td_h, 0.0, WALK_TOUCHDOWN_HEIGHT_TOLERANCE_M,
            _within(td_h, 0.0, WALK_TOUCHDOWN_HEIGHT_TOLERANCE_M), "m")
        place = walk.get("touchdown_placement_error_max_m")
        errors["footstep_position_error_m"] = _entry(
            place, 0.0, WALK_PLACEMENT_TOLERANCE_M,
            _within(place, 0.0, WALK_PLACEMENT_TOLERANCE_M), "m")
    if task.get("kind") == "squat":
        squats = (meta.get("squat") or {}).get("squats") or [None] * int(task["count"])
        depth = float(task["depth"])
        for i, sq in enumerate(squats):
            reached = None if sq is None else sq["depth_m"]
            errors[f"squat{i + 1}_depth_m"] = _entry(
                reached, depth, SQUAT_DEPTH_RELATIVE_TOLERANCE * depth,
                _within(reached, depth, SQUAT_DEPTH_RELATIVE_TOLERANCE * depth), "m")
            back = None if sq is None else sq["end_offset_m"]
            errors[f"squat{i + 1}_com_return_m"] = _entry(
                back, 0.0, SQUAT_RETURN_TOLERANCE_M, _within(back, 0.0, SQUAT_RETURN_TOLERANCE_M),
                "m")
    clearance = meta.get("obstacle_clearance")
    if clearance is not None:  # obstacles: no foot or shank inside a box at any knot
        d = clearance.get("min_distance_m")
        errors["obstacle_clearance_m"] = _entry(d, 0.0, None, clearance.get("passed") is True
                                                and d is not None, "m (>= 0)")
    if task.get("kind") in ("jump", "walk", "squat"):
        vmax = (meta.get("final_state") or {}).get("max_abs_velocity")
        errors["final_max_abs_velocity"] = _entry(
            vmax, 0.0, FINAL_VELOCITY_TOLERANCE,
            vmax is not None and bool(np.isfinite(vmax)) and vmax < FINAL_VELOCITY_TOLERANCE,
            "m/s, rad/s")
    return all(e["ok"] for e in errors.values()), errors
