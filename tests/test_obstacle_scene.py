"""Obstacle boxes of a scene: MuJoCo model, knot clearance, physics-check report, validation.

Talos (example-robot-data, ``arms_free``) in its nominal posture (half sitting, soles flat at
z = 0). Its foot groups hold the sole box and the foot link's collision mesh, its shank groups
the collision meshes of the knee link (the shin) and of the ankle pitch link.
"""
import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from conftest import ROOT, config, load_script
from wbto.pipeline import check
from wbto.robots import is_available, load_robot
from wbto.simulation.clearance import obstacle_clearance
from wbto.simulation.mapping import StateMap
from wbto.simulation.mjcf import build_model, scene_boxes
from wbto.simulation.run import flight_mask, simulate_plan

CONFIGS = ROOT / "configs"
SIM = yaml.safe_load((CONFIGS / "simulation.yaml").read_text())
D = 0.05  # m, gap between the toe of the sole rectangle and the box in front of it
#: a box right in front of the shins (x 0.12..0.16 m): clear of the feet (foot mesh x <= 0.096
#: m), through the knee links (their convex hulls reach x = 0.199 m forward at 0.07..0.46 m)
SHIN_BOX = {"name": "shin", "center": [0.14, 0.0, 0.25], "size": [0.04, 1.0, 0.5]}


def box(name, x_min, size=(0.2, 1.0, 0.1)):
    """A box standing on the ground, centred on y = 0, its face towards -x at ``x_min``."""
    return {"name": name, "center": [x_min + size[0] / 2, 0.0, size[2] / 2], "size": list(size)}


@pytest.fixture(scope="module")
def models(talos):
    """(model without boxes, model with the shin box), meshes on."""
    return build_model(talos, SIM), build_model(talos, SIM, boxes=[SHIN_BOX])


def toe_x(robot) -> float:
    """World x (m) of the front edge of the sole rectangles (the robot config's sole length) at
    the nominal posture."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_nominal)
    fronts = [data.oMf[f.frame_id].act(np.array([f.length / 2, 0.0, 0.0]))[0]
              for f in robot.feet.values()]
    assert np.ptp(fronts) < 1e-9  # both feet side by side
    return float(fronts[0])


def posed(robot, mj, q):
    data = mujoco.MjData(mj.model)
    data.qpos[:] = StateMap(robot, mj.model).qpos(q)
    mujoco.mj_forward(mj.model, data)
    return data


def static_wrenches(robot):
    """(joint torques (nu,), sole wrenches (2, 6) in the sole frames) holding the nominal
    posture, the weight split over both soles (least-norm)."""
    model, data, q = robot.model, robot.model.createData(), robot.q_nominal
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    jac = np.vstack([pin.getFrameJacobian(model, data, foot.frame_id, pin.LOCAL)
                     for foot in robot.feet.values()])
    wrenches = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
    return g[6:] - jac[:, 6:].T @ wrenches, wrenches.reshape(2, 6)


# ------------------------------------------------------------------------------------------------
# model

def test_no_boxes_model_is_the_default(talos, models):
    plain, with_box = models
    for boxes in ((), [], None):
        other = build_model(talos, SIM, boxes=boxes)
        assert other.spec.to_xml() == plain.spec.to_xml()
        assert other.model.ngeom == plain.model.ngeom
    assert plain.box_geoms == {} and plain.leg_geoms == {}
    # without boxes the only colliding geoms are the soles (contype) and the floor (conaffinity)
    m = plain.model
    colliding = {g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]}
    assert colliding == set(plain.sole_geoms.values()) | {plain.floor_geom}
    assert with_box.model.ngeom == m.ngeom + 1
    assert with_box.spec.to_xml() != plain.spec.to_xml()
    assert scene_boxes({}) == [] and scene_boxes({"scene": {"boxes": []}}) == []
    with pytest.raises(ValueError, match="positive size"):
        scene_boxes({"scene": {"boxes": [dict(SHIN_BOX, size=[0.1, 0.0, 0.1])]}})


def test_leg_groups_and_collision_bits(talos, models):
    _, mj = models
    m = mj.model

    def bodies(geoms):
        return {m.body(m.geom_bodyid[g]).name for g in geoms}

    for side in ("left", "right"):
        foot, shank = mj.leg_geoms[side]["foot"], mj.leg_geoms[side]["shank"]
        assert bodies(foot) == {f"leg_{side}_6_link", f"{side}_sole_link"}
        assert bodies(shank) == {f"leg_{side}_4_link", f"leg_{side}_5_link"}
        assert mj.sole_geoms[side] in foot
        for g in set(foot + shank) - {mj.sole_geoms[side]}:
            assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
            assert (m.geom_contype[g], m.geom_conaffinity[g]) == (2, 0)
    gid = mj.box_geoms["shin"]
    assert m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX
    np.testing.assert_allclose(m.geom_size[gid], [0.02, 0.5, 0.25])
    # standing on the floor (the foot meshes reach 0.5 mm below the sole plane, the ankle and
    # foot meshes touch) with the box through both shins: the leg geoms touch the box only
    data = posed(talos, mj, talos.q_nominal)
    pairs = {tuple(sorted((int(c.geom1), int(c.geom2)))) for c in data.contact[:data.ncon]}
    shanks = {g for s in mj.leg_geoms.values() for g in s["shank"]}
    assert {p for p in pairs if mj.floor_geom in p} == {
        tuple(sorted((mj.floor_geom, g))) for g in mj.sole_geoms.values()}
    others = {p for p in pairs if mj.floor_geom not in p}
    assert others and all(gid in p for p in others)
    assert {p[0] if p[1] == gid else p[1] for p in others} <= shanks


def test_rh5_leg_groups():
    """RH5: the knee link's collision box is the shank, the four contact spheres of the ankle
    force-torque link and the sole box are the foot (no names in the code: the same rule)."""
    cfg = yaml.safe_load((CONFIGS / "robots" / "rh5.yaml").read_text())
    if not is_available(cfg):
        pytest.skip("robot 'rh5' unavailable: set WBTO_RH5_DIR")
    robot = load_robot(cfg, "fixed_arms")
    mj = build_model(robot, SIM, boxes=[SHIN_BOX])
    m = mj.model
    for side, s in (("left", "L"), ("right", "R")):
        foot, shank = mj.leg_geoms[side]["foot"], mj.leg_geoms[side]["shank"]
        assert [m.body(m.geom_bodyid[g]).name for g in shank] == [f"L{s}Knee_Link"]
        assert m.geom_type[shank[0]] == mujoco.mjtGeom.mjGEOM_BOX
        spheres = [g for g in foot if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        assert len(spheres) == 4 and len(foot) == 5 and mj.sole_geoms[side] in foot


# ------------------------------------------------------------------------------------------------
# clearance of the knots

def test_box_through_the_shins_is_flagged(talos):
    res = obstacle_clearance(talos, talos.x_nominal[None], [SHIN_BOX], SIM)
    shin = res["boxes"]["shin"]
    # the knee hulls reach 0.199 m forward, the box's back face is at 0.12 m
    assert shin["shank"]["min_distance_m"] == pytest.approx(-0.0787, abs=2e-3)
    assert shin["foot"]["min_distance_m"] > 0.01  # the feet stay behind the box
    assert res["passed"] is False and res["penetrating_knots"] == 1
    assert res["min_distance_m"] == shin["shank"]["min_distance_m"]
    assert shin["shank"]["knot"] == 0 and shin["shank"]["time_s"] is None
    json.dumps(res, allow_nan=False)


def test_box_in_front_of_the_toes(talos, models):
    """Knot 0 stands 0.02 m back, knot 1 at the nominal posture, D = 0.05 m in front of the
    sole rectangles' toe (from the config's sole length 0.20 m).

    Expected foot distance: D minus how far the foot's collision mesh sticks out in front of
    the sole rectangle (Talos: 4.5 mm; its hull's front vertex lies within the box's height
    and width, so the distance is the x gap). The sole box alone is exactly D away."""
    front = toe_x(talos)
    obstacle = box("front", front + D)
    xs = np.tile(talos.x_nominal, (2, 1))
    xs[0, 0] -= 0.02
    res = obstacle_clearance(talos, xs, [obstacle], SIM, t=[0.0, 0.5])
    foot = res["boxes"]["front"]["foot"]
    assert res["passed"] is True and res["penetrating_knots"] == 0
    assert foot["knot"] == 1 and foot["time_s"] == 0.5

    _, mj = models
    data = posed(talos, mj, talos.q_nominal)
    m = mj.model
    meshes = [g for g in mj.leg_geoms["left"]["foot"] + mj.leg_geoms["right"]["foot"]
              if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    lx, _, lz = obstacle["size"]
    tip = -np.inf
    for g in meshes:
        mesh = m.geom_dataid[g]
        verts = m.mesh_vert[m.mesh_vertadr[mesh]:m.mesh_vertadr[mesh] + m.mesh_vertnum[mesh]]
        world = data.geom_xpos[g] + verts @ data.geom_xmat[g].reshape(3, 3).T
        tip = max(tip, world[(world[:, 2] >= 0) & (world[:, 2] <= lz), 0].max())
    sticks_out = tip - front
    assert 0.0 <= sticks_out < 0.005
    assert foot["min_distance_m"] == pytest.approx(D - sticks_out, abs=1e-6)
    assert abs(foot["min_distance_m"] - D) < 0.005
    # the sole box alone: exactly D (the brief's sole rectangle, bottom face on the ground)
    far = box("front", front + D)
    mj_box = build_model(talos, dict(SIM, meshes=False), boxes=[far])
    data = posed(talos, mj_box, talos.q_nominal)
    for sole in mj_box.sole_geoms.values():
        d = mujoco.mj_geomDistance(mj_box.model, data, mj_box.box_geoms["front"], sole, 1.0,
                                   None)
        assert d == pytest.approx(D, abs=1e-6)
    assert res["boxes"]["front"]["shank"]["min_distance_m"] > foot["min_distance_m"]


def test_no_boxes_no_clearance(talos):
    res = obstacle_clearance(talos, talos.x_nominal[None], [])
    assert res["passed"] is True and res["min_distance_m"] is None and res["boxes"] == {}


# ------------------------------------------------------------------------------------------------
# physics-check stage

def write_standing_solution(folder, scene=None):
    """A 2-knot standing plan of Talos, with consistent torques and sole wrenches."""
    robot = load_robot(config("robots", "talos"), "arms_free")
    tau, wrenches = static_wrenches(robot)
    n = 2
    arrays = {"t": np.arange(n + 1) * 0.01, "xs": np.tile(robot.x_nominal, (n + 1, 1)),
              "us": np.tile(tau, (n, 1)), "knot_kind": np.array(["contact"] * n),
              "wrench_left": np.tile(wrenches[0], (n, 1)),
              "wrench_right": np.tile(wrenches[1], (n, 1)),
              "in_contact_left": np.ones(n, bool), "in_contact_right": np.ones(n, bool)}
    np.savez(folder / "sol.npz", **arrays)
    meta = {"robot": {"name": "talos", "reduction": "arms_free"}, "experiment": "standing",
            "solver": "test", "status": "converged"}
    if scene is not None:
        meta["scene"] = scene
    (folder / "sol.json").write_text(json.dumps(meta))
    return folder / "sol.npz", folder / "sol.json"


def test_check_reports_obstacles_without_failing(tmp_path, capfd):
    outs = {}
    for case, scene in (("none", None), ("empty", {"boxes": []}), ("shin", {"boxes": [SHIN_BOX]})):
        folder = tmp_path / case
        folder.mkdir()
        npz, sol = write_standing_solution(folder, scene)
        outs[case] = folder / "check.json"
        result = check.run(npz, sol, CONFIGS / "robots" / "talos.yaml", outs[case])
        assert result["passed"] and check.failure_message(result) is None
    err = capfd.readouterr().err
    assert outs["none"].read_bytes() == outs["empty"].read_bytes()
    assert "obstacles" not in json.loads(outs["none"].read_text())
    flagged = json.loads(outs["shin"].read_text())["obstacles"]
    assert flagged["passed"] is False and flagged["penetrating_knots"] == 3
    assert flagged["boxes"]["shin"]["shank"]["time_s"] == 0.0
    assert err.count("obstacle clearance") == 1 and "FLAGGED" in err


# ------------------------------------------------------------------------------------------------
# MuJoCo validation

def test_robot_dropped_onto_a_box_touches_it(talos):
    """Standing Talos released 5 mm above a 4 cm box under both feet: it lands on the box (the
    floor is never touched), the contacts are reported; without the box there are none."""
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, talos.q_nominal)
    soles = np.array([data.oMf[f.frame_id].translation for f in talos.feet.values()])
    centre = soles.mean(axis=0)
    step = {"name": "step", "center": [centre[0], centre[1], 0.02], "size": [0.4, 0.5, 0.04]}
    tau, _ = static_wrenches(talos)
    xs = np.tile(talos.x_nominal, (3, 1))
    xs[:, 2] += 0.045
    plan = {"t": np.array([0.0, 0.05, 0.1]), "xs": xs, "us": np.tile(tau, (2, 1)),
            "knot_kind": np.array(["contact"] * 2)}
    cfg = dict(SIM, hold_s=0.1, progress_interval=0)
    pd = yaml.safe_load((CONFIGS / "controllers" / "pd.yaml").read_text())
    arrays, summary = simulate_plan(talos, plan, pd, cfg, boxes=[step])
    hits = summary["obstacle_contacts"]
    steps = len(arrays["t"])
    assert hits["count_steps"] > steps // 2 and hits["boxes"]["step"] == hits["count_steps"]
    assert 0.0 < hits["first_time_s"] < 0.05  # released 5 mm above: not at once, soon
    assert 0.0 < hits["max_penetration_m"] < 0.01
    assert {"left_sole_link", "right_sole_link"} <= set(hits["robot_bodies"])
    assert flight_mask(arrays["contact_force_left"], arrays["contact_force_right"]).all()
    _, plain = simulate_plan(talos, plan, pd, dict(cfg, hold_s=0.0))
    assert "obstacle_contacts" not in plain


# ------------------------------------------------------------------------------------------------
# snapshots

def test_snapshot_figure_frames_the_boxes(talos):
    """The snapshots script passes the solution's boxes to the renderer: the camera (computed
    without GL) frames a box 2.5 m ahead of the robot; the sidecar lists the boxes."""
    script = load_script("workflow/scripts/figures/snapshots.py", "wbto_fig_snapshots_boxes")
    x = np.concatenate([talos.q_nominal, np.zeros(talos.model.nv)])
    plan = {"t": np.array([0.0, 0.1]), "xs": np.tile(x, (2, 1)),
            "knot_kind": np.array(["contact"])}
    far = box("far", 2.5)
    meta = {"robot": {"name": "talos", "reduction": "arms_free"}, "experiment": "boxes",
            "solver": "penalty", "status": "converged"}

    def no_gl(*args, render=True, **kwargs):
        if render:
            raise script.render.RenderUnavailable("no GL in this test")
        return script.render.render_plan(*args, render=False, **kwargs)

    numbers = {}
    for case, scene in (("plain", None), ("boxes", {"boxes": [far]})):
        _, numbers[case] = script.snapshot_figure(
            talos, plan, dict(meta, scene=scene) if scene else meta, {"meshes": True},
            frames=2, height=48, render_plan=no_gl)
    assert "boxes" not in numbers["plain"] and numbers["boxes"]["boxes"] == [far]
    plain, boxed = numbers["plain"]["camera"], numbers["boxes"]["camera"]
    assert plain["lookat"][0] < 0.2 < 1.0 < boxed["lookat"][0]
    assert boxed["image_px"][0] > plain["image_px"][0]  # wider: robot and box side by side
