"""Is a saved plan executable by flat, rigid feet? Contact admissibility, from the saved arrays.

The physics check (:mod:`wbto.simulation.physics_check`) sees the dynamics only: a plan whose
Newton-Euler equations hold may still ask for a contact no flat sole can give. This module
checks, knot by knot and for each foot in contact (``in_contact_{foot}``), with the saved sole
wrench ``w = (f, tau)`` (sole frame, N and N m; N s and N m s at impulse knots, which are
checked alike: every condition is homogeneous in ``w``):

* ``normal_force``: unilaterality, ``f_z >= 0``;
* ``friction``: the friction pyramid of the robot's ``mu``, ``|f_x|, |f_y| <= mu f_z``;
* ``cop``: the centre of pressure inside the sole rectangle (``length x width`` of the robot
  config, centred on the sole frame), reported as the margin to its nearest edge (m, negative
  outside): ``-max(A_cop w) / f_z`` with ``A_cop`` the four CoP rows
  (:func:`wbto.residuals.cop_matrix`); under a normal force below 1 % of the robot's weight
  (a sole about to leave the ground or just landing) divided by that 1 % instead, so that the
  ill-defined CoP of a vanishing force counts by the moment it leaves uncompensated;
* ``yaw_moment``: the moment about the normal within the bounds of a rectangular sole with the
  friction pyramid at each corner (Caron, Pham, Nakamura, "Stability of surface contacts for
  humanoid robots", ICRA 2015, eq. 14), ``tau_min <= tau_z <= tau_max`` with::

      tau_min = -mu (X + Y) f_z + |Y f_x - mu tau_x| + |X f_y - mu tau_y|
      tau_max = +mu (X + Y) f_z - |Y f_x + mu tau_x| - |X f_y + mu tau_y|

  (``X``, ``Y``: half length and half width). Together with the three conditions above this is
  the exact wrench cone of the sole (tests/test_admissibility.py checks it against the cone
  spanned by the corner forces);

and over each contact phase of each foot (a run of knots in contact, with the state after its
last knot), the sole pose against the pose at the phase's first knot (where it landed):

* ``sole_sink`` / ``sole_lift``: displacement along the landing sole's normal, downwards /
  upwards (m);
* ``sole_slip``: tangential displacement (m);
* ``sole_rotation``: rotation angle (deg, of ``R_0' R``);

and over every knot the joint positions against their range (``joint_range``, margin in rad,
negative outside). The limits (:data:`LIMITS`) are those of the issue that introduced the check:
0.5 mm, 0.1 deg; forces to 1e-4 of the robot's weight (penalty plans meet their conditions to a
residual), CoP and joint range to 0.1 mm and 1e-4 rad.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..residuals import cop_matrix, friction_matrix, yaw_matrix

LIMITS = {
    "force_tolerance_weight": 1.0e-4,   # of m g: normal force, friction and yaw rows (N, N m)
    "cop_tolerance_m": 1.0e-4,          # CoP outside the sole by at most this (m)
    "sole_normal_m": 5.0e-4,            # sink / lift over a contact phase (m)
    "sole_tangential_m": 5.0e-4,        # slip over a contact phase (m)
    "sole_rotation_deg": 0.1,           # rotation over a contact phase (deg)
    "joint_range_tolerance_rad": 1.0e-4,
    "cop_force_floor_weight": 1.0e-2,   # of m g: the smallest f_z a CoP margin is divided by
}
"""Acceptance limits of :func:`contact_admissibility` (SI units unless named)."""

CHECKS = ("normal_force", "friction", "cop", "yaw_moment", "sole_sink", "sole_lift",
          "sole_slip", "sole_rotation", "joint_range")
"""The conditions, in report order."""


def wrench_rows(wrench: np.ndarray, mu: float, half_length: float, half_width: float,
                force_floor: float = 0.0) -> dict:
    """Per condition the violation of one wrench (> 0 violated): ``normal_force`` (N),
    ``friction`` (N), ``yaw_moment`` (N m) and the CoP ``cop_margin`` (m: the distance of the
    CoP inside the nearest sole edge, ``-max(A_cop w) / max(f_z, force_floor)``; NaN without
    normal force). The rows are those of the planner's terms (:mod:`wbto.residuals`)."""
    w = np.asarray(wrench, float)
    fz = w[2]
    margin = np.nan
    if fz > 0:
        margin = -float((cop_matrix(half_length, half_width) @ w).max()) / max(fz, force_floor)
    return {"normal_force": -fz, "friction": float((friction_matrix(mu)[:4] @ w).max()),
            "yaw_moment": float((yaw_matrix(mu, half_length, half_width) @ w).max()),
            "cop_margin": margin}


def contact_phases(flags: np.ndarray) -> list:
    """[(first, last)] knot ranges (inclusive) of the runs of True in ``flags`` (N,)."""
    flags = np.asarray(flags, bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flags.astype(int), [0]])))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def sole_poses(robot, xs) -> dict:
    """Per foot the (N+1,) list of ``pin.SE3`` sole placements of the saved states."""
    model = robot.model
    data = model.createData()
    out = {f: [] for f in robot.feet}
    for x in np.asarray(xs, float):
        pin.framesForwardKinematics(model, data, x[:model.nq])
        for foot, spec in robot.feet.items():
            out[foot].append(data.oMf[spec.frame_id].copy())
    return out


def _worst(entry: dict, value: float, **where) -> None:
    if value > entry["value"]:
        entry.update(value=float(value), **where)


def contact_admissibility(robot, arrays: dict, limits: dict | None = None) -> dict:
    """The report of the module docstring for one plan.

    ``robot``: the :class:`wbto.robots.Robot` of the plan; ``arrays``: the solution npz as a dict
    (``xs`` (N+1, nq+nv), ``wrench_{foot}`` (N, 6), ``in_contact_{foot}`` (N,)).
    Returned (JSON-ready)::

        executable   every condition within its limit
        failed       the names of the conditions that are not
        limits       the limits used (:data:`LIMITS` updated with ``limits``)
        checks       per condition: value (the worst violation, in the unit of ``unit``; for
                     ``cop`` and ``joint_range`` the smallest margin, negative outside), limit,
                     ok, and where: knot, foot (contact conditions), phase_first_knot (sole
                     conditions), joint (joint range); knot -1 when nothing was checked
    """
    lim = dict(LIMITS, **(limits or {}))
    xs = np.asarray(arrays["xs"], float)
    weight = robot.mass * 9.81
    ftol = lim["force_tolerance_weight"] * weight
    mu = robot.friction_coefficient
    checks = {name: {"value": -np.inf, "knot": -1} for name in CHECKS}
    checks["cop"]["value"] = np.inf
    poses = sole_poses(robot, xs)
    for foot, spec in robot.feet.items():
        flags = np.asarray(arrays.get(f"in_contact_{foot}", []), bool)
        wrenches = np.asarray(arrays.get(f"wrench_{foot}", np.zeros((0, 6))), float)
        X, Y = 0.5 * spec.length, 0.5 * spec.width
        for k in np.flatnonzero(flags):
            rows = wrench_rows(wrenches[k], mu, X, Y, lim["cop_force_floor_weight"] * weight)
            for name in ("normal_force", "friction", "yaw_moment"):
                _worst(checks[name], rows[name], knot=int(k), foot=foot)
            if np.isfinite(rows["cop_margin"]) and rows["cop_margin"] < checks["cop"]["value"]:
                checks["cop"].update(value=float(rows["cop_margin"]), knot=int(k), foot=foot)
        for first, last in contact_phases(flags):
            M0 = poses[foot][first]
            for k in range(first, min(last + 1, len(xs) - 1) + 1):
                M = poses[foot][k]
                d = M0.rotation.T @ (M.translation - M0.translation)
                where = {"knot": k, "foot": foot, "phase_first_knot": first}
                _worst(checks["sole_sink"], -d[2], **where)
                _worst(checks["sole_lift"], d[2], **where)
                _worst(checks["sole_slip"], float(np.hypot(d[0], d[1])), **where)
                angle = float(np.linalg.norm(pin.log3(M0.rotation.T @ M.rotation)))
                _worst(checks["sole_rotation"], np.degrees(angle), **where)
    nq = robot.model.nq
    lo, hi = robot.position_limits
    q = xs[:, 7:nq]
    margin = np.minimum(q - lo, hi - q)
    if margin.size:
        k, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
        checks["joint_range"].update(value=float(margin[k, j]), knot=int(k),
                                     joint=robot.actuated_joints[j])
    spec = {"normal_force": (ftol, "N", False), "friction": (ftol, "N", False),
            "yaw_moment": (ftol, "N m", False), "cop": (-lim["cop_tolerance_m"], "m", True),
            "sole_sink": (lim["sole_normal_m"], "m", False),
            "sole_lift": (lim["sole_normal_m"], "m", False),
            "sole_slip": (lim["sole_tangential_m"], "m", False),
            "sole_rotation": (lim["sole_rotation_deg"], "deg", False),
            "joint_range": (-lim["joint_range_tolerance_rad"], "rad", True)}
    for name, (limit, unit, margin_kind) in spec.items():
        c = checks[name]
        if not np.isfinite(c["value"]):  # nothing checked (no contact knot, no joint)
            c["value"] = None
            c["ok"] = True
        else:
            c["ok"] = bool(c["value"] >= limit) if margin_kind else bool(c["value"] <= limit)
        c["limit"] = float(limit)
        c["unit"] = unit
        c["kind"] = "margin" if margin_kind else "violation"
    failed = [name for name in CHECKS if not checks[name]["ok"]]
    return {"executable": not failed, "failed": failed,
            "limits": {k: float(v) for k, v in lim.items()}, "checks": checks}


def summary(report: dict) -> dict:
    """The numbers of a report that tables show: worst sink, slip (mm), rotation (deg), CoP
    margin (mm), joint range margin (rad), worst force row (N) and the verdict."""
    c = report["checks"]

    def mm(name):
        v = c[name]["value"]
        return None if v is None else 1e3 * v

    forces = [c[n]["value"] for n in ("normal_force", "friction", "yaw_moment")
              if c[n]["value"] is not None]
    return {"executable": report["executable"], "sink_mm": mm("sole_sink"),
            "slip_mm": mm("sole_slip"), "rotation_deg": c["sole_rotation"]["value"],
            "cop_margin_mm": mm("cop"), "joint_margin_rad": c["joint_range"]["value"],
            "force_violation_n": max(forces) if forces else None, "failed": report["failed"]}
