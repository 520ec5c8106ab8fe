"""How demanding a motion is (the thesis's difficulty table of its hardware chapter), from the
saved data: the problem description (contacts, phases, impulses, steps) and the solution npz
(CoM, soles, wrenches).

Per motion: the surface contacts (fewest and most feet in contact at a running knot), the base
motion (horizontal CoM travel from the first to the last knot and the vertical CoM range, m),
the swing-foot motion (highest sole above the ground while the other foot or no foot is in
contact, m; 0 when both feet stay down), the step sequence (footsteps of a walk, jumps of a
sequence, squats), the impacts (impulse knots), the dynamic forces (peak summed vertical sole
force over the weight, running knots) and the flight phases (count and total time, s).
"""
from __future__ import annotations

import numpy as np


def survived_push(study: dict | None, at: str) -> tuple:
    """(largest survived push as a fraction of the weight, case) of the situation ``at``
    (``hold``, ``double_support``) of a push-study JSON (data/pushes/...): (None, None) when it
    was not studied, (None, "not_applicable"), (0.0, "falls_unpushed"), else
    (``largest_survived``, "bracketed" or "survives_upper")."""
    result = ((study or {}).get("results") or {}).get(at) or {}
    case = result.get("case")
    if case in (None, "not_applicable"):
        return None, case
    return (0.0 if case == "falls_unpushed" else result.get("largest_survived")), case


#: the mark of a push that the robot survived at the largest push tried (a lower bound)
AT_LEAST = ">="


def push_cell(study: dict | None, at: str, digits: int = 2) -> str | None:
    """The largest survived push of ``at`` as the chapter-6 tables write it: '0' (falls without
    a push), '>=1' (:data:`AT_LEAST`: survives the largest push tried), else the fraction with
    ``digits`` decimals; None when not studied or not applicable."""
    from .latex import num

    value, case = survived_push(study, at)
    if value is None:
        return None
    if case == "falls_unpushed":
        return "0"
    return (AT_LEAST if case == "survives_upper" else "") + num(value, digits)


def plan_rmse(validation: dict):
    """The joint RMSE over the planned motion of a validation JSON (its ``joint_rmse.plan``,
    older files: ``overall`` or a number)."""
    rmse = validation.get("joint_rmse")
    return rmse.get("plan", rmse.get("overall")) if isinstance(rmse, dict) else rmse


def flight_phases(desc: dict) -> list:
    """Phases of the description without contacts (not impulses)."""
    return [p for p in desc["phases"] if not p["contacts"] and not p.get("impulse")]


def step_sequence(desc: dict) -> tuple:
    """(count, kind) of the motion's steps: footsteps (walk), jumps, squats, or (0, 'none')."""
    task = desc.get("task") or {}
    kind = task.get("kind")
    if kind == "walk":
        return len(task.get("footsteps") or []), "footsteps"
    if kind == "jump":
        return int(task.get("count", 1)), "jumps"
    if kind == "squat":
        return int(task.get("count", 1)), "squats"
    return 0, "none"


def motion_difficulty(desc: dict, arrays: dict, weight_n: float) -> dict:
    """The characteristics of the module docstring; ``arrays``: the solution npz (``com``
    (N+1, 3), ``foot_left``/``foot_right`` (N+1, 3), ``wrench_left``/``wrench_right`` (N, 6),
    ``in_contact_left``/``in_contact_right`` (N,), ``knot_kind`` (N,), ``t`` (N+1,))."""
    kinds = np.asarray(arrays["knot_kind"]).astype(str)
    running = kinds != "impulse"
    left = np.asarray(arrays["in_contact_left"], bool)
    right = np.asarray(arrays["in_contact_right"], bool)
    count = (left.astype(int) + right.astype(int))[running]
    com = np.asarray(arrays["com"], float)
    travel = float(np.linalg.norm(com[-1, :2] - com[0, :2]))
    vertical = float(np.ptp(com[:, 2]))
    swing = 0.0
    for side, flags in (("left", left), ("right", right)):
        lifted = ~flags & running
        if lifted.any():
            z = np.asarray(arrays[f"foot_{side}"], float)[:-1, 2]
            swing = max(swing, float(z[lifted].max()))
    fz = (np.asarray(arrays["wrench_left"], float)[:, 2]
          + np.asarray(arrays["wrench_right"], float)[:, 2])[running]
    flights = flight_phases(desc)
    dt = float(desc["dt"])
    steps, step_kind = step_sequence(desc)
    return {"contacts_min": int(count.min()), "contacts_max": int(count.max()),
            "com_travel_m": travel, "com_vertical_range_m": vertical,
            "swing_height_m": swing, "steps": steps, "step_kind": step_kind,
            "impacts": int((kinds == "impulse").sum()),
            "peak_force_bw": float(fz.max() / weight_n) if len(fz) else 0.0,
            "flight_phases": len(flights),
            "flight_time_s": float(sum(p["knots"] for p in flights) * dt)}
