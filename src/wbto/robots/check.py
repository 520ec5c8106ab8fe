"""What a robot config resolves to, and whether it can stand: ``wbto robot check CONFIG``.

:func:`check_robot` loads the config as the pipeline does (sole frames, limits, rotor inertia,
link inertias mended by ``model_fixes``, nominal posture, every reduction), builds the MuJoCo
model of every reduction (meshes off) and returns a :class:`RobotReport`: the sole frames and
their height and tilt above the ground in the nominal posture, the mass, what ``model_fixes``
mended, the joints of each reduction, the joint limits, and the nominal centre of mass against
the support polygon (the convex hull of both sole rectangles). Its ``problems`` name the config
key of each refusal: soles not flat on the ground (height or tilt above the tolerances of
``robot_check`` in configs/config.yaml), the CoM outside the support polygon, link inertias
that MuJoCo refuses (every such link at once, :func:`wbto.robots.fixes.inertia_defects`, and
what MuJoCo's compiler says: the ``model_fixes`` key that mends it), or a mimic joint pair that
a reduction keeps free. :func:`format_report` is the text the command line prints.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..analysis.zmp import convex_hull
from . import fixes
from .loader import (collision_rectangles, configured_model, free_joint_sets, load_robot,
                     mended_urdf, one_dof_joints, reduction_joints, sole_frame_placement,
                     urdf_text)


@dataclass
class RobotReport:
    name: str
    urdf: str
    mass: float  # (kg)
    nominal_source: str  # "srdf", "joints" or "standing"
    soles: dict  # side -> {frame, link, defined_by, height_m, tilt_rad, length_m, width_m, ...}
    reductions: dict  # name -> [joint names]
    limits: dict  # joint -> {position: [lo, hi], velocity, torque, armature, overridden}
    com: list  # (3,) nominal CoM (m)
    support_polygon: list  # [[x, y], ...] counter-clockwise
    com_margin_m: float  # signed distance of the CoM to the polygon's edge (> 0: inside)
    collision_soles: dict = field(default_factory=dict)  # side -> rectangle of the collisions
    problems: list = field(default_factory=list)  # [(config key, message)]
    #: what model_fixes mended: [{"link", "fix", "before", "after"}] (wbto.robots.fixes)
    model_fixes: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def polygon_margin(polygon: np.ndarray, point: np.ndarray) -> float:
    """Signed distance (> 0 inside) of ``point`` to the edges of a convex counter-clockwise
    ``polygon`` (k, 2)."""
    margins = []
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)  # inward (ccw)
        margins.append(float(normal @ (point - a)))
    return min(margins)


def sole_corners(placement: pin.SE3, length: float, width: float) -> np.ndarray:
    """(4, 3) world corners of a sole rectangle centred on its frame."""
    local = [(sx * length / 2, sy * width / 2, 0.0) for sx in (1, -1) for sy in (1, -1)]
    return np.array([placement.act(np.array(c)) for c in local])


def _nominal_source(nominal: dict) -> tuple:
    if "standing" in nominal:
        return "standing", "nominal.standing"
    if "srdf_configuration" in nominal:
        return "srdf", "nominal.srdf_configuration"
    return "joints", "nominal.joints"


def check_robot(robot_cfg: dict, tolerances: dict) -> RobotReport:
    """Resolve ``robot_cfg`` (a validated robot config) and check that it stands.

    ``tolerances``: ``{"sole_height": m, "sole_tilt": rad, "com_margin": m}`` (configs/
    config.yaml ``robot_check``): a sole is flat on the ground when its height is at most
    ``sole_height`` and the angle between its z axis and the vertical at most ``sole_tilt``;
    the CoM must lie at least ``com_margin`` inside the support polygon."""
    name = robot_cfg["name"]
    model, robot_cfg, urdf, _, q = configured_model(robot_cfg)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    com = pin.centerOfMass(model, data, q)
    source, nominal_key = _nominal_source(robot_cfg["nominal"])
    length, width = float(robot_cfg["sole"]["length"]), float(robot_cfg["sole"]["width"])
    soles, corners, problems = {}, [], []
    for side, spec in robot_cfg["feet"].items():
        fid = model.getFrameId(spec["frame"])
        placement = data.oMf[fid]
        normal = placement.rotation[:, 2]  # angle of the sole's z axis to the vertical
        tilt = float(np.arctan2(np.linalg.norm(normal[:2]), normal[2]))
        height = float(placement.translation[2])
        parent = model.frames[model.frames[fid].parentFrame].name
        soles[side] = {"frame": spec["frame"], "link": spec.get("link", parent),
                       "defined_by": "config" if "link" in spec else "urdf",
                       "offset": (sole_frame_placement(spec).translation.tolist()
                                  if "link" in spec else None),
                       "position_m": placement.translation.tolist(), "height_m": height,
                       "tilt_rad": tilt, "length_m": length, "width_m": width,
                       "rectangle_from": robot_cfg["sole"].get("from", "config")}
        corners.append(sole_corners(placement, length, width))
        if abs(height) > tolerances["sole_height"] or tilt > tolerances["sole_tilt"]:
            problems.append((nominal_key, f"{name}: the {side} sole ({spec['frame']}) is not "
                             f"flat on the ground in the nominal posture: height "
                             f"{height:.3g} m (tolerance {tolerances['sole_height']:g}), tilt "
                             f"{tilt:.3g} rad (tolerance {tolerances['sole_tilt']:g}); set "
                             f"{nominal_key} (or nominal.align_feet_to_ground, or "
                             f"nominal.standing) so that both soles lie flat at z = 0"))
    polygon = convex_hull(np.concatenate(corners)[:, :2])
    margin = polygon_margin(polygon, com[:2])
    if margin < tolerances["com_margin"]:
        problems.append((nominal_key, f"{name}: the nominal CoM ({com[0]:.4f}, {com[1]:.4f}) m "
                         f"is {'outside' if margin < 0 else 'too close to the edge of'} the "
                         f"support polygon (margin {margin:.4f} m, needed "
                         f"{tolerances['com_margin']:g} m); change {nominal_key} or the sole "
                         f"frames (feet.*)"))
    reductions = {r: reduction_joints(model, robot_cfg, r) for r in robot_cfg["reductions"]}
    overridden = set(robot_cfg.get("joint_limits") or {})
    limits = {}
    for joint in one_dof_joints(model):
        j = model.joints[model.getJointId(joint)]
        limits[joint] = {
            "position": [float(model.lowerPositionLimit[j.idx_q]),
                         float(model.upperPositionLimit[j.idx_q])],
            "velocity": float(model.velocityLimit[j.idx_v]),
            "torque": float(model.effortLimit[j.idx_v]),
            "armature": float(model.armature[j.idx_v]),
            "nominal": float(q[j.idx_q]),
            "overridden": joint in overridden}
    problems += model_problems(robot_cfg, model, urdf)
    return RobotReport(
        name=name, urdf=str(urdf), mass=float(sum(i.mass for i in model.inertias)),
        nominal_source=source, soles=soles, reductions=reductions, limits=limits,
        com=com.tolist(), support_polygon=polygon.tolist(), com_margin_m=margin,
        collision_soles=collision_rectangles(robot_cfg, urdf, model), problems=problems,
        model_fixes=mended_urdf(robot_cfg, urdf)[1])


def model_problems(robot_cfg: dict, model: pin.Model, urdf) -> list:
    """[(config key, message)] of the links whose inertias MuJoCo refuses, after
    ``model_fixes``: every such link of the URDF (:func:`wbto.robots.fixes.inertia_defects`,
    one message per ``model_fixes`` key), then what MuJoCo's compiler says of the model of each
    reduction (meshes off) that the first part does not already name (a link and the key that
    mends it, parsed from its message; other refusals under the key ``urdf``; a mimic pair kept
    free under ``reductions.<name>``). ``model``: the full model (:func:`configured_model`);
    every reduction is loaded."""
    from ..simulation.mjcf import MimicJointError, build_model

    name = robot_cfg["name"]
    defects = fixes.inertia_defects(urdf_text(robot_cfg, urdf),
                                    free_joint_sets(model, robot_cfg))
    problems = fixes.defect_problems(defects, name)
    named = {(d["link"], d["fix"]) for d in defects}
    for reduction in robot_cfg["reductions"]:  # every reduction builds, in MuJoCo too
        robot = load_robot(robot_cfg, reduction)
        try:
            build_model(robot, {"meshes": False})
        except MimicJointError as error:
            problems.append((f"reductions.{reduction}", f"{name}: {error}"))
        except ValueError as error:
            link, mends = fixes.mujoco_refusal(str(error))
            if link is not None and any((link, fix) in named for fix in mends):
                continue
            first = str(error).strip().splitlines()[0].removeprefix("Error: ")
            first = first.split("; use 'balanceinertia'")[0]  # (model_fixes.inertia instead)
            where = f" (link {link})" if link else ""
            todo = (f"; set {' and '.join(fixes.FIX_VALUES[f] for f in mends)}" if mends
                    else "")
            problems.append((fixes.FIX_KEYS[mends[0]] if mends else "urdf",
                             f"{name}: MuJoCo refuses the model of reduction '{reduction}': "
                             f"{first}{where}{todo}"))
    return problems


def format_report(report: RobotReport) -> str:
    """The text of ``wbto robot check``."""
    lines = [f"robot {report.name}: {report.urdf}",
             f"  mass {report.mass:.3f} kg, {len(report.limits)} one-dof joints, nominal "
             f"posture from {report.nominal_source}"]
    lines.append("  soles (nominal posture):")
    for side, s in report.soles.items():
        how = (f"link {s['link']} + offset {np.round(s['offset'], 4).tolist()} m"
               if s["defined_by"] == "config" else f"URDF frame on {s['link']}")
        lines.append(f"    {side:5s} {s['frame']} ({how}): height {s['height_m']:+.2e} m, tilt "
                     f"{s['tilt_rad']:.2e} rad, at x {s['position_m'][0]:+.4f} y "
                     f"{s['position_m'][1]:+.4f} m, rectangle {s['length_m']:g} x "
                     f"{s['width_m']:g} m"
                     + (" (sole.from: collision)" if s["rectangle_from"] == "collision" else ""))
    for side, rect in report.collision_soles.items():
        lines.append(f"    {side:5s} collision geometry of {rect['link']} (boxes, sphere centres): "
                     f"{rect['length']:.4f} x {rect['width']:.4f} m, centred at "
                     f"({rect['centre'][0]:+.4f}, {rect['centre'][1]:+.4f}) m in the sole frame")
    c = report.com
    lines.append(f"  CoM ({c[0]:+.4f}, {c[1]:+.4f}, {c[2]:.4f}) m, "
                 f"{'inside' if report.com_margin_m > 0 else 'OUTSIDE'} the support polygon "
                 f"(margin {report.com_margin_m:.4f} m)")
    if report.model_fixes:
        lines.append("  model_fixes (link inertias mended in the URDF text, for Pinocchio and "
                     "MuJoCo alike):")
        for rec in report.model_fixes:
            unit = "kg" if rec["fix"] == "min_mass" else "kg m^2 (principal moments)"
            lines.append(f"    {rec['link']} {rec['fix']}: "
                         f"[{', '.join(f'{v:.4g}' for v in rec['before'])}] -> "
                         f"[{', '.join(f'{v:.4g}' for v in rec['after'])}] {unit}")
    lines.append("  reductions (joints kept free):")
    for reduction, joints in report.reductions.items():
        lines.append(f"    {reduction}: {len(joints)} joints: {', '.join(joints)}")
    lines.append("  limits: joint  position (rad)  velocity (rad/s)  torque (N m)  armature  "
                 "nominal (rad)  [* = joint_limits override]")
    width = max(len(j) for j in report.limits)
    for joint, lim in report.limits.items():
        lo, hi = lim["position"]
        lines.append(f"    {joint:{width}s} [{lo:+.4f}, {hi:+.4f}] {lim['velocity']:8.3f} "
                     f"{lim['torque']:8.2f} {lim['armature']:8.4f} {lim['nominal']:+.4f}"
                     f"{' *' if lim['overridden'] else ''}")
    for key, message in report.problems:
        lines.append(f"  REFUSED ({key}): {message}")
    if report.ok:
        lines.append("  ok: both soles flat on the ground, CoM over the support polygon, "
                     "MuJoCo builds every reduction")
    return "\n".join(lines)
