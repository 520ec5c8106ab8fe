"""Clearance between a saved plan's legs and the obstacle boxes of its scene, knot by knot.

The legs are those of the MuJoCo model of :func:`.mjcf.build_model` with the boxes (meshes
on), posed at every knot state by :class:`.mapping.StateMap` and ``mj_kinematics``. For every
knot, box and leg (left, right) MuJoCo's ``mj_geomDistance`` gives the smallest *signed*
distance (m) between the box and each geom of two groups (:func:`.mjcf.leg_geoms`):

* ``foot``: the sole box (sole length x width x ``contact.sole_thickness``, bottom face on the
  sole plane) and the URDF ``<collision>`` geoms of the foot (the subtree of the ankle's last
  joint);
* ``shank``: the URDF ``<collision>`` geoms from the knee joint's child body down to the foot.

Negative = penetration depth (the geoms overlap), 0 = touching. Meshes are measured by their
convex hull, as MuJoCo collides them; the distance is exact (GJK/EPA) for convex shapes, not
limited by any margin. Only knot states are measured, never states between knots.
"""
from __future__ import annotations

import mujoco
import numpy as np

from .mapping import StateMap
from .mjcf import build_model, scene_boxes

GROUPS = ("foot", "shank")
_FAR = 1e3  # m, distmax of mj_geomDistance: every distance below it is exact


def _geom_label(model: mujoco.MjModel, g: int) -> str:
    body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
    kind = mujoco.mjtGeom(int(model.geom_type[g])).name[len("mjGEOM_"):].lower()
    if kind == "mesh":
        kind += " " + mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MESH,
                                        int(model.geom_dataid[g]))
    return f"{body}/{name or kind}"


def obstacle_clearance(robot, xs, boxes, sim_cfg: dict | None = None, t=None) -> dict:
    """Smallest signed distance (m) of each box to the feet and to the shanks over a plan.

    ``xs``: (N+1, nx) knot states (Pinocchio order: base position, base quaternion x y z w,
    joints, velocities; only the nq configuration entries are used); ``boxes``: the
    ``scene.boxes`` list (see :func:`.mjcf.scene_boxes`); ``sim_cfg``: the
    ``configs/simulation.yaml`` mapping (its ``meshes`` is overridden: on); ``t``: (N+1,) knot
    times (s), optional. Returns::

        {"passed": every distance >= 0, "min_distance_m": smallest distance (None: no box),
         "penetrating_knots": knots where some distance < 0, "knots": N+1,
         "boxes": {name: {group: {"min_distance_m", "knot", "time_s", "side"}}},
         "geoms": {side: {group: [body/geom labels]}}}

    ``group`` is ``foot`` / ``shank``; ``time_s`` is None without ``t``; a group without
    geoms has ``min_distance_m`` None.
    """
    boxes = scene_boxes({"scene": {"boxes": list(boxes)}})
    xs = np.atleast_2d(np.asarray(xs, float))
    result = {"passed": True, "min_distance_m": None, "penetrating_knots": 0,
              "knots": int(len(xs)), "boxes": {}, "geoms": {}}
    if not boxes:
        return result
    mj = build_model(robot, dict(sim_cfg or {}, meshes=True), boxes=boxes)
    model, data = mj.model, mujoco.MjData(mj.model)
    smap = StateMap(robot, model)
    pairs = [(name, box_geom, side, group, geom) for name, box_geom in mj.box_geoms.items()
             for side, groups in mj.leg_geoms.items() for group in GROUPS
             for geom in groups[group]]
    dist = np.full((len(xs), len(pairs)), np.inf)
    for k, x in enumerate(xs):
        data.qpos[:] = smap.qpos(x[:robot.model.nq])
        mujoco.mj_kinematics(model, data)
        for j, (_, box_geom, _, _, geom) in enumerate(pairs):
            dist[k, j] = mujoco.mj_geomDistance(model, data, box_geom, geom, _FAR, None)
    times = None if t is None else np.asarray(t, float)
    for name in mj.box_geoms:
        entry = {}
        for group in GROUPS:
            cols = [j for j, p in enumerate(pairs) if p[0] == name and p[3] == group]
            if not cols:
                entry[group] = {"min_distance_m": None, "knot": None, "time_s": None,
                                "side": None}
                continue
            k, j = np.unravel_index(np.argmin(dist[:, cols]), (len(xs), len(cols)))
            entry[group] = {"min_distance_m": float(dist[k, cols[j]]), "knot": int(k),
                            "time_s": None if times is None else float(times[k]),
                            "side": pairs[cols[j]][2]}
        result["boxes"][name] = entry
    smallest = float(dist.min()) if pairs else None
    result.update({
        "passed": smallest is None or smallest >= 0.0, "min_distance_m": smallest,
        "penetrating_knots": int(np.any(dist < 0.0, axis=1).sum()),
        "geoms": {side: {group: [_geom_label(model, g) for g in groups[group]]
                         for group in GROUPS} for side, groups in mj.leg_geoms.items()}})
    return result
