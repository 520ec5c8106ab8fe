"""Any humanoid by configuration (configs/robots/g1.yaml is the third robot, no code):

* sole frames defined by a link and an offset, in Pinocchio and in MuJoCo;
* the standing posture solved by inverse kinematics (nominal.standing): both soles flat at z = 0;
* reductions by regular expressions and globs;
* ``wbto robot check``: what a config resolves to, and the refusals (exit status 2, the key);
* no module of src/wbto names a robot.
"""
import copy
import re
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from wbto.cli import main
from wbto.config.validate import ConfigError, check, check_robot_model, load_config, read_yaml
from wbto.robots import load_robot
from wbto.robots.check import check_robot, format_report
from wbto.robots.loader import (SoleError, collision_rectangles, configured_model, full_model,
                                 match_joints, nominal_configuration, resolve_sole, robot_root)
from wbto.robots.posture import PostureError
from wbto.simulation import StateMap, build_model

ROOT = Path(__file__).resolve().parents[1]
G1_LEGS = [f"{side}_{joint}_joint" for side in ("left", "right")
           for joint in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")]
WAIST = ["waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"]
G1_ARMS = [f"{side}_{joint}_joint" for side in ("left", "right")
           for joint in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")]
FLAT = 1e-8  # (m, rad) both soles flat at z = 0


def robot_cfg(name):
    return check(yaml.safe_load((ROOT / "configs" / "robots" / f"{name}.yaml").read_text()),
                 "robot", f"configs/robots/{name}.yaml")


def tolerances():
    return read_yaml(ROOT / "configs" / "config.yaml")["robot_check"]


def sole_errors(model, q, frames):
    """{frame: (height m, |log3 R| rad)} at q."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    out = {}
    for frame in frames:
        placement = data.oMf[model.getFrameId(frame)]
        out[frame] = (placement.translation[2], np.linalg.norm(pin.log3(placement.rotation)))
    return out


# ---------------------------------------------------------------- sole frames by link + offset

def test_g1_sole_frames_are_the_configured_offsets_of_their_links():
    cfg = robot_cfg("g1")
    robot = load_robot(cfg, "arms_free")
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_nominal)
    for side, spec in cfg["feet"].items():
        link = data.oMf[robot.model.getFrameId(spec["link"], pin.FrameType.BODY)]
        sole = data.oMf[robot.feet[side].frame_id]
        offset = link.actInv(sole)
        assert np.allclose(offset.translation, spec["translation"], atol=1e-12)
        assert np.allclose(offset.rotation, pin.rpy.rpyToMatrix(*spec["rpy"]), atol=1e-12)
        assert robot.model.frames[robot.feet[side].frame_id].type == pin.FrameType.OP_FRAME


def test_an_offset_frame_reproduces_a_urdf_sole_frame():
    """Talos's left sole defined by its ankle link and the URDF's offset (as a lab would write
    it): the same world placement as the URDF's sole frame, in Pinocchio and in MuJoCo."""
    cfg = robot_cfg("talos")
    model, _, _ = full_model(cfg)
    data = model.createData()
    q = nominal_configuration(model, cfg, robot_root(cfg))
    pin.framesForwardKinematics(model, data, q)
    link = data.oMf[model.getFrameId("leg_left_6_link", pin.FrameType.BODY)]
    urdf_sole = data.oMf[model.getFrameId("left_sole_link")]
    offset = link.actInv(urdf_sole)
    custom = copy.deepcopy(cfg)
    custom["feet"]["left"] = {"frame": "my_left_sole", "link": "leg_left_6_link",
                              "translation": offset.translation.tolist(),
                              "rpy": pin.rpy.matrixToRpy(offset.rotation).tolist()}
    custom = check(custom, "robot", "custom talos")
    mine = load_robot(custom, "fixed_arms")
    ref = load_robot(cfg, "fixed_arms")
    assert np.allclose(mine.q_nominal, ref.q_nominal, atol=1e-12)
    dm, dr = mine.model.createData(), ref.model.createData()
    pin.framesForwardKinematics(mine.model, dm, mine.q_nominal)
    pin.framesForwardKinematics(ref.model, dr, ref.q_nominal)
    a, b = dm.oMf[mine.feet["left"].frame_id], dr.oMf[ref.feet["left"].frame_id]
    assert np.allclose(a.homogeneous, b.homogeneous, atol=1e-12)
    # MuJoCo: the sole boxes are placed from the sole frames, so they coincide too
    sim, soles = {"meshes": False}, []
    for robot in (mine, ref):
        mj = build_model(robot, sim)
        mdata = mujoco.MjData(mj.model)
        mdata.qpos[:] = StateMap(robot, mj.model).qpos(robot.q_nominal)
        mujoco.mj_forward(mj.model, mdata)
        soles.append(mdata.geom_xpos[mj.sole_geoms["left"]].copy())
    assert np.allclose(soles[0], soles[1], atol=1e-9)


def test_g1_mujoco_sole_boxes_lie_on_the_floor():
    cfg = robot_cfg("g1")
    robot = load_robot(cfg, "arms_free")
    sim = read_yaml(ROOT / "configs" / "simulation.yaml")
    sim = {**sim, "meshes": False}
    mj = build_model(robot, sim)
    data = mujoco.MjData(mj.model)
    data.qpos[:] = StateMap(robot, mj.model).qpos(robot.q_nominal)
    mujoco.mj_forward(mj.model, data)
    thickness = sim["contact"]["sole_thickness"]
    pdata = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pdata, robot.q_nominal)
    for side, foot in robot.feet.items():
        gid = mj.sole_geoms[side]
        sole = pdata.oMf[foot.frame_id]
        expected = sole.translation + sole.rotation @ np.array([0, 0, thickness / 2])
        assert np.allclose(data.geom_xpos[gid], expected, atol=1e-9)
        assert data.geom_xpos[gid][2] - thickness / 2 == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(mj.model.geom_size[gid][:2], [foot.length / 2, foot.width / 2])


@pytest.mark.parametrize("foot, key", [
    ({"frame": "x", "link": "no_such_link"}, "feet.left.link"),
    ({"frame": "left_ankle_roll_link", "link": "left_ankle_roll_link"}, "feet.left.frame"),
    ({"frame": "no_such_frame"}, "feet.left.frame"),
])
def test_bad_sole_frames_name_the_key(foot, key):
    cfg = robot_cfg("g1")
    cfg["feet"]["left"] = foot
    with pytest.raises(ConfigError) as err:
        check_robot_model(cfg, "g1.yaml")
    assert key in str(err.value)


def test_an_offset_needs_a_link():
    cfg = robot_cfg("g1")
    cfg["feet"]["left"] = {"frame": "left_ankle_roll_link", "translation": [0, 0, -0.03]}
    with pytest.raises(ConfigError) as err:
        check(cfg, "robot", "g1.yaml")
    assert "feet.left" in str(err.value) and "link" in str(err.value)


# ---------------------------------------------------------------- standing posture (IK)

def test_g1_standing_posture_puts_both_soles_flat_at_zero():
    cfg = robot_cfg("g1")
    model, _, _ = full_model(cfg)
    q = nominal_configuration(model, cfg, robot_root(cfg))
    errors = sole_errors(model, q, [f["frame"] for f in cfg["feet"].values()])
    for frame, (height, tilt) in errors.items():
        assert abs(height) <= FLAT and tilt <= FLAT, (frame, height, tilt)
    assert q[2] == cfg["nominal"]["standing"]["base_height"]  # the base height is kept
    assert np.allclose(q[3:7], [0, 0, 0, 1])  # upright base
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    assert np.all(q[7:] >= lower[7:]) and np.all(q[7:] <= upper[7:])
    # the joints outside `standing.joints` keep the angles of nominal.joints
    elbow = model.joints[model.getJointId("left_elbow_joint")].idx_q
    assert q[elbow] == cfg["nominal"]["joints"]["left_elbow_joint"]
    # the solve moved the legs: the initial guess was not standing
    knee = model.joints[model.getJointId("left_knee_joint")].idx_q
    assert abs(q[knee] - cfg["nominal"]["joints"]["left_knee_joint"]) > 0.1


def test_standing_posture_with_a_knee_bend():
    cfg = robot_cfg("g1")
    standing = dict(cfg["nominal"]["standing"])
    del standing["base_height"]
    standing["knee_bend"] = {"joints": {"glob": ["*_knee_joint"]}, "angle": 0.5}
    cfg["nominal"]["standing"] = standing
    cfg = check(cfg, "robot", "g1 knee bend")
    model, _, _ = full_model(cfg)
    q = nominal_configuration(model, cfg, robot_root(cfg))
    for frame, (height, tilt) in sole_errors(model, q, ["left_sole", "right_sole"]).items():
        assert abs(height) <= FLAT and tilt <= FLAT, (frame, height, tilt)
    for knee in ("left_knee_joint", "right_knee_joint"):
        assert q[model.joints[model.getJointId(knee)].idx_q] == 0.5
    base_height = robot_cfg("g1")["nominal"]["standing"]["base_height"]
    assert q[2] > base_height  # less bend than 0.73 rad: a higher pelvis


def test_standing_posture_out_of_reach_names_the_key():
    cfg = robot_cfg("g1")
    cfg["nominal"]["standing"]["base_height"] = 0.9  # legs straight reach about 0.79 m
    model, _, _ = full_model(cfg)
    with pytest.raises(PostureError) as err:
        nominal_configuration(model, cfg, robot_root(cfg))
    assert err.value.key == "nominal.standing" and "nominal.standing" in str(err.value)


def test_standing_posture_is_deterministic():
    cfg = robot_cfg("g1")
    model, _, _ = full_model(cfg)
    a = nominal_configuration(model, cfg, robot_root(cfg))
    b = nominal_configuration(full_model(cfg)[0], cfg, robot_root(cfg))
    assert a.tobytes() == b.tobytes()


def test_standing_names_joints_of_the_robot():
    """A standing block beside an SRDF configuration is allowed (solved from it,
    test_standing_solved_from_the_srdf_configuration); one whose joints are another robot's
    names the key."""
    cfg = robot_cfg("talos")
    cfg["nominal"]["standing"] = robot_cfg("g1")["nominal"]["standing"]
    with pytest.raises(ValueError, match="nominal.standing.joints"):
        configured_model(check(cfg, "robot", "talos.yaml"))


# ---------------------------------------------------------------- reductions by pattern

def test_g1_pattern_reductions():
    cfg = robot_cfg("g1")
    assert list(load_robot(cfg, "fixed_arms").actuated_joints) == G1_LEGS + WAIST
    free = load_robot(cfg, "arms_free")
    assert sorted(free.actuated_joints) == sorted(G1_LEGS + WAIST + G1_ARMS)
    assert free.nu == 23 and "left_wrist_roll_joint" in free.locked_joints


def test_selection_forms_agree():
    model, _, _ = full_model(robot_cfg("g1"))
    by_list = match_joints(model, G1_LEGS, "k")
    by_regex = match_joints(model, {"regex": [r"(left|right)_(hip|knee|ankle)_.*"]}, "k")
    by_glob = match_joints(model, {"glob": ["left_[hka]*", "right_[hka]*"]}, "k")
    by_union = match_joints(model, {"names": G1_LEGS[:6], "glob": ["right_[hka]*"]}, "k")
    assert by_list == by_regex == by_glob == by_union == G1_LEGS


@pytest.mark.parametrize("selection, key", [
    ({"regex": ["arm_.*"]}, "reductions.arms_free.regex[0]"),
    ({"regex": ["(unclosed"]}, "reductions.arms_free.regex[0]"),
    ({"glob": ["*_wing_*"]}, "reductions.arms_free.glob[0]"),
    ({"names": ["left_knee"]}, "reductions.arms_free.names[0]"),
    (["left_knee_joint", "left_knee"], "reductions.arms_free[1]"),
])
def test_bad_reduction_patterns_name_the_key(selection, key):
    cfg = robot_cfg("g1")
    cfg["reductions"]["arms_free"] = selection
    with pytest.raises(ConfigError) as err:
        check_robot_model(cfg, "g1.yaml")
    assert key in str(err.value)


def test_list_reductions_are_unchanged():
    talos = load_robot(robot_cfg("talos"), "fixed_arms")
    assert list(talos.actuated_joints) == robot_cfg("talos")["reductions"]["fixed_arms"]


# ---------------------------------------------------------------- robot check

def test_g1_robot_check():
    report = check_robot(robot_cfg("g1"), tolerances())
    assert report.ok, report.problems
    assert report.mass == pytest.approx(33.34114202, abs=1e-6)
    assert report.nominal_source == "standing"
    assert {s["frame"] for s in report.soles.values()} == {"left_sole", "right_sole"}
    assert all(abs(s["height_m"]) < FLAT for s in report.soles.values())
    assert report.com_margin_m > 0
    assert len(report.reductions["fixed_arms"]) == 15 and len(report.limits) == 29
    text = format_report(report)
    assert "left_sole" in text and "33.341 kg" in text and "ok:" in text


def test_robot_check_refuses_soles_off_the_ground(capsys):
    cfg = robot_cfg("g1")
    del cfg["nominal"]["standing"]  # the initial guess: bent legs in the air
    report = check_robot(cfg, tolerances())
    assert not report.ok and report.problems[0][0] == "nominal.joints"


def test_robot_check_refuses_a_com_outside_the_support_polygon():
    cfg = robot_cfg("g1")
    for spec in cfg["feet"].values():
        spec["translation"] = [0.4, 0.0, -0.035]  # soles 0.4 m ahead of the ankles
    cfg["sole"] = {"length": 0.17, "width": 0.06}  # (sole.from: collision would refuse them)
    report = check_robot(cfg, tolerances())
    assert [key for key, _ in report.problems] == ["nominal.standing"]
    assert "support polygon" in report.problems[0][1] and report.com_margin_m < 0


def test_robot_check_cli(tmp_path, capsys):
    assert main(["-C", str(ROOT), "robot", "check", "g1"]) == 0
    out = capsys.readouterr().out
    assert "left_sole" in out and "fixed_arms: 15 joints" in out
    cfg = yaml.safe_load((ROOT / "configs" / "robots" / "g1.yaml").read_text())
    cfg["nominal"]["base_position"] = [0.0, 0.0, 0.8]
    del cfg["nominal"]["standing"]
    bad = tmp_path / "g1.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    assert main(["-C", str(ROOT), "robot", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "nominal.joints" in err and "not flat on the ground" in err
    # an unknown robot names the positional argument, not an option
    assert main(["-C", str(ROOT), "robot", "check", "nosuchrobot"]) == 2
    err = capsys.readouterr().err
    assert "CONFIG = 'nosuchrobot'" in err and "--robot" not in err and "talos" in err


# ---------------------------------------------------------------- no robot in the library

def test_no_module_names_a_robot():
    names = sorted(p.stem for p in (ROOT / "configs" / "robots").glob("*.yaml"))
    assert {"talos", "rh5", "g1"} <= set(names)
    alternatives = "|".join(map(re.escape, names))
    word = re.compile(rf"(?<![A-Za-z0-9_])({alternatives})(?![A-Za-z0-9_])", re.I)
    hits = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
            for p in sorted((ROOT / "src" / "wbto").rglob("*.py"))
            for i, line in enumerate(p.read_text().splitlines(), 1) if word.search(line)]
    assert not hits, "robot names in the library:\n" + "\n".join(hits)


# ---------------------------------------------------------------- sole rectangle of the collisions

def test_g1_sole_rectangle_is_that_of_its_collision_spheres():
    raw = robot_cfg("g1")
    assert raw["sole"] == {"from": "collision"}  # the config gives no numbers
    cfg = load_config(ROOT / "configs" / "robots" / "g1.yaml", "robot")
    # the four spheres' centres: x -0.05..0.12 m, y -0.03..0.03 m in the link frame
    assert cfg["sole"] == {"from": "collision", "length": 0.17, "width": 0.06}
    assert resolve_sole(cfg) == cfg  # resolving twice gives the same config
    rects = collision_rectangles(cfg, robot_root(cfg) / cfg["urdf"])
    for side, rect in rects.items():
        assert rect["link"] == cfg["feet"][side]["link"]
        assert rect["length"] == pytest.approx(cfg["sole"]["length"], abs=1e-12)
        assert rect["width"] == pytest.approx(cfg["sole"]["width"], abs=1e-12)
        assert np.allclose(rect["centre"], 0.0, atol=1e-12)
    # the optimiser's feet and the check's report use the resolved rectangle
    robot = load_robot(raw, "fixed_arms")
    assert {(f.length, f.width) for f in robot.feet.values()} == {(0.17, 0.06)}


INERTIAL = ('<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
            'iyz="0"/></inertial>')
URDF_BOX_FOOT = f"""<robot name="boxfoot">
  <link name="base">{INERTIAL}</link>
  <joint name="ankle" type="revolute"><parent link="base"/><child link="foot"/>
    <origin xyz="0 0 -0.5" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <link name="foot">{INERTIAL}
    <collision><origin xyz="0.05 0.01 -0.04" rpy="0 0 0"/>
      <geometry><box size="0.22 0.09 0.02"/></geometry></collision>
  </link>
</robot>"""


def test_sole_rectangle_of_a_collision_box(tmp_path):
    urdf = tmp_path / "boxfoot.urdf"
    urdf.write_text(URDF_BOX_FOOT)
    feet = {"left": {"frame": "sole", "link": "foot", "translation": [0.05, 0.01, -0.05],
                     "rpy": [0.0, 0.0, 0.0]}}
    rect = collision_rectangles({"name": "boxfoot", "feet": feet}, urdf)["left"]
    assert rect["length"] == pytest.approx(0.22) and rect["width"] == pytest.approx(0.09)
    assert np.allclose(rect["centre"], 0.0, atol=1e-12)
    feet["left"]["translation"] = [0.0, 0.0, -0.05]  # frame at the ankle: rectangle ahead of it
    feet["left"]["rpy"] = [0.0, 0.0, np.pi / 2]      # and x along the link's y
    rect = collision_rectangles({"name": "boxfoot", "feet": feet}, urdf)["left"]
    assert rect["length"] == pytest.approx(0.09) and rect["width"] == pytest.approx(0.22)
    assert np.allclose(rect["centre"], [0.01, -0.05], atol=1e-12)


def box_foot_robot(tmp_path, translation):
    """A one-foot robot config on URDF_BOX_FOOT with ``sole: {from: collision}``."""
    urdf = tmp_path / "boxfoot.urdf"
    urdf.write_text(URDF_BOX_FOOT)
    feet = {"left": {"frame": "sole", "link": "foot", "translation": translation,
                     "rpy": [0.0, 0.0, 0.0]}}
    return {"name": "boxfoot", "feet": feet, "sole": {"from": "collision"}}, urdf


def test_sole_from_collision_resolves_the_box(tmp_path):
    cfg, urdf = box_foot_robot(tmp_path, [0.05, 0.01, -0.05])
    assert resolve_sole(cfg, urdf)["sole"] == {"from": "collision", "length": 0.22,
                                               "width": 0.09}
    cfg["sole"].update(length=0.22, width=0.09)  # the same numbers given too: accepted
    assert resolve_sole(cfg, urdf)["sole"]["length"] == 0.22
    given = {"name": "boxfoot", "feet": cfg["feet"], "sole": {"length": 0.2, "width": 0.1}}
    assert resolve_sole(given, urdf) is given  # numbers only: nothing read from the URDF


@pytest.mark.parametrize("translation, sole, key, words", [
    ([0.0, 0.0, -0.05], {}, "feet.left.translation", "centred at (+0.0500, +0.0100) m"),
    ([0.05, 0.01, -0.05], {"length": 0.2}, "sole.length", "the collision geometry gives 0.22"),
])
def test_sole_from_collision_refusals(tmp_path, translation, sole, key, words):
    cfg, urdf = box_foot_robot(tmp_path, translation)
    cfg["sole"].update(sole)
    with pytest.raises(SoleError) as err:
        resolve_sole(cfg, urdf)
    assert err.value.key == key and words in err.value.allowed


def test_sole_from_collision_refuses_a_foot_without_boxes_or_spheres(tmp_path):
    cfg, urdf = box_foot_robot(tmp_path, [0.05, 0.01, -0.05])
    urdf.write_text(URDF_BOX_FOOT.replace('<box size="0.22 0.09 0.02"/>',
                                          '<cylinder radius="0.05" length="0.02"/>'))
    with pytest.raises(SoleError) as err:
        resolve_sole(cfg, urdf)
    assert err.value.key == "sole.from" and "no collision box or sphere" in err.value.allowed


def test_load_config_names_the_sole_key(tmp_path):
    cfg = yaml.safe_load((ROOT / "configs" / "robots" / "g1.yaml").read_text())
    cfg["sole"] = {"from": "collision", "width": 0.08}
    path = tmp_path / "g1.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError) as err:
        load_config(path, "robot")
    assert "sole.width" in str(err.value) and "gives 0.06 m" in str(err.value)
    cfg["sole"] = {"width": 0.08}
    with pytest.raises(ConfigError) as err:
        check(cfg, "robot", "g1.yaml")
    assert "sole.length" in str(err.value) and "sole.from: collision" in str(err.value)


@pytest.mark.parametrize("mutate, message", [
    (lambda c: c["nominal"]["standing"].update(knee_bend={"joints": ["x"], "angle": 0.3}),
     "nominal.standing = [\"base_height\", \"knee_bend\"] is invalid: exactly one of"),
    (lambda c: c["nominal"]["standing"].pop("base_height"),
     "nominal.standing = [] is invalid: exactly one of"),
    (lambda c: c["reductions"].update(arms_free={"regexp": ["x"]}),
     "reductions.arms_free.regexp: unknown key (did you mean 'regex'?"),
    (lambda c: c["reductions"].update(arms_free={}), "reductions.arms_free = {} is invalid"),
    (lambda c: c["reductions"].update(arms_free={"glob": "x"}),
     "reductions.arms_free.glob = 'x' is invalid: must be a list"),
    (lambda c: c["feet"]["left"].update(rpy=[0, 0]), "feet.left.rpy = [0, 0] is invalid"),
    (lambda c: c["nominal"]["standing"].update(tolerance=-1),
     "nominal.standing.tolerance = -1 is invalid"),
])
def test_hostile_robot_configs(mutate, message):
    cfg = yaml.safe_load((ROOT / "configs" / "robots" / "g1.yaml").read_text())
    mutate(cfg)
    with pytest.raises(ConfigError) as err:
        check(cfg, "robot", "g1.yaml")
    assert message in str(err.value)


# ---------------------------------------------------------------- the posture in the description

def test_description_saves_the_solved_posture_and_solve_refuses_a_stale_one():
    import json

    from wbto.config.validate import load_config
    from wbto.pipeline.generate import describe
    from wbto.pipeline.solve import solve_description

    cfg = robot_cfg("g1")
    exp = load_config(ROOT / "configs" / "experiments" / "jump_vertical.yaml", "experiment")
    desc = json.loads(json.dumps(describe(cfg, exp)))  # as written and read back
    robot = load_robot(cfg, exp["reduction"])
    assert np.asarray(desc["robot"]["q_nominal"]).tobytes() == robot.q_nominal.tobytes()
    assert np.array_equal(desc["x0"][:robot.model.nq], robot.q_nominal)
    desc["robot"]["q_nominal"][7] += 1e-3
    solver = load_config(ROOT / "configs" / "solvers" / "penalty.yaml", "solver")
    with pytest.raises(ValueError, match="robot.q_nominal"):
        solve_description(desc, solver)


# ---------------------------------------------------------------- armature from the config

def test_armature_from_the_config_first_entry_wins():
    cfg = robot_cfg("g1")
    cfg["rotor_inertia"] = {"source": "config", "armature": [
        {"joints": {"glob": ["*_knee_joint"]}, "value": 0.03},
        {"joints": {"regex": [".*_(hip|knee|ankle)_.*"]}, "value": 0.02}]}
    cfg = check(cfg, "robot", "g1 armature")
    check_robot_model(cfg, "g1 armature")
    robot = load_robot(cfg, "arms_free")
    by_joint = dict(zip(robot.actuated_joints, robot.armature))
    assert by_joint["left_knee_joint"] == 0.03 and by_joint["right_ankle_roll_joint"] == 0.02
    assert by_joint["waist_yaw_joint"] == 0.0 and by_joint["left_elbow_joint"] == 0.0
    assert np.all(np.asarray(robot.model.armature[:6]) == 0.0)
    mj = build_model(robot, {"meshes": False})
    for name, value in by_joint.items():
        jid = mujoco.mj_name2id(mj.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert mj.model.dof_armature[mj.model.jnt_dofadr[jid]] == value


def test_armature_from_the_config_needs_entries_that_match():
    cfg = robot_cfg("g1")
    cfg["rotor_inertia"] = {"source": "config"}
    with pytest.raises(ConfigError, match="rotor_inertia.armature"):
        check_robot_model(check(cfg, "robot", "g1.yaml"), "g1.yaml")
    cfg["rotor_inertia"] = {"source": "config",
                            "armature": [{"joints": {"glob": ["*_wing_*"]}, "value": 0.01}]}
    with pytest.raises(ConfigError, match=r"rotor_inertia.armature\[0\].joints.glob\[0\]"):
        check_robot_model(check(cfg, "robot", "g1.yaml"), "g1.yaml")


def test_joint_groups_of_the_kinematics_figure(tmp_path):
    """`joint_groups` (label -> regex) must be a non-empty mapping of patterns; G1's select its
    legs and waist, one joint in exactly one column."""
    import re

    import yaml as _yaml

    from wbto.config.validate import ConfigError, load_config

    g1 = load_config(ROOT / "configs" / "robots" / "g1.yaml", "robot")
    names = ["left_hip_pitch_joint", "left_knee_joint", "right_ankle_roll_joint",
             "waist_yaw_joint", "left_elbow_joint"]
    columns = {label: [n for n in names if re.fullmatch(rx, n)]
               for label, rx in g1["joint_groups"].items()}
    assert columns == {"left leg": ["left_hip_pitch_joint", "left_knee_joint"],
                       "right leg": ["right_ankle_roll_joint"], "torso": ["waist_yaw_joint"]}
    bad = dict(_yaml.safe_load((ROOT / "configs" / "robots" / "g1.yaml").read_text()),
               joint_groups={})
    path = tmp_path / "g1.yaml"
    path.write_text(_yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match="joint_groups"):
        load_config(path, "robot")


# ---------------------------------------------------------------- joint groups in the weights

@pytest.mark.parametrize("name, torso", [("talos", ["torso_1_joint", "torso_2_joint"]),
                                         ("g1", WAIST)])
def test_group_overrides_weigh_the_robots_torso(name, torso):
    """``posture_weights.group_overrides.torso`` reaches the joints of the robot config's
    ``joint_groups.torso`` (Talos torso_*, G1 waist_*) and no others."""
    from wbto.problems.terms import state_weights

    robot = load_robot(load_config(ROOT / "configs" / "robots" / f"{name}.yaml", "robot"),
                       "fixed_arms")
    w = {"base_position": 1.0, "base_orientation": 2.0, "joint_position": 3.0,
         "group_overrides": {"torso": 50.0}, "base_velocity": 4.0, "joint_velocity": 5.0}
    joints = state_weights(robot, w)[6:6 + robot.nu]
    heavy = [j for j, value in zip(robot.actuated_joints, joints) if value == 50.0]
    assert heavy == torso
    assert set(joints) == {3.0, 50.0}
    w["joint_overrides"] = {torso[0]: 7.0}  # a joint pattern comes before the group
    assert state_weights(robot, w)[6 + robot.actuated_joints.index(torso[0])] == 7.0
    w["group_overrides"] = {"tail": 1.0}
    with pytest.raises(ValueError, match="group_overrides.tail: robot '.*' has no joint group"):
        state_weights(robot, w)


def test_validate_all_refuses_a_group_a_robot_lacks(tmp_path):
    import shutil

    from wbto.config.validate import validate_all

    configs = tmp_path / "configs"
    shutil.copytree(ROOT / "configs", configs)
    talos = configs / "robots" / "talos.yaml"
    cfg = yaml.safe_load(talos.read_text())
    del cfg["joint_groups"]["torso"]
    talos.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError) as err:
        validate_all(configs / "config.yaml", root=tmp_path)
    assert "posture_weights.group_overrides.torso" in str(err.value)
    assert "robot 'talos' has joint_groups ['left leg', 'right leg']" in str(err.value)


# ---------------------------------------------------------------- nominal posture on an SRDF

def _talos_nominal(**nominal):
    cfg = read_yaml(ROOT / "configs" / "robots" / "talos.yaml")
    cfg["nominal"] = dict(cfg["nominal"], **nominal)
    return check(cfg, "robot", "talos.yaml")


def _joint(model, q, name):
    return float(q[model.joints[model.getJointId(name)].idx_q])


def test_nominal_joints_and_base_rpy_apply_on_top_of_the_srdf_configuration():
    """nominal.joints and base_rpy beside srdf_configuration change the posture (they were
    accepted and ignored); the other joints keep the SRDF's angles."""
    model, _, _, _, q_srdf = configured_model(_talos_nominal())
    model, _, _, _, q = configured_model(_talos_nominal(joints={"arm_left_1_joint": 0.3},
                                                        base_rpy=[0.0, 0.0, 0.5]))
    assert _joint(model, q_srdf, "arm_left_1_joint") != pytest.approx(0.3)
    assert _joint(model, q, "arm_left_1_joint") == pytest.approx(0.3)
    others = [n for n in model.names[2:] if n != "arm_left_1_joint"]
    assert all(_joint(model, q, n) == _joint(model, q_srdf, n) for n in others)
    yaw = pin.rpy.matrixToRpy(pin.Quaternion(q[3:7]).toRotationMatrix())[2]
    assert yaw == pytest.approx(0.5) and q[2] == pytest.approx(q_srdf[2])


def test_standing_solved_from_the_srdf_configuration():
    """nominal.standing beside srdf_configuration (refused by the schema before): the legs are
    solved from the SRDF's posture, here with the base 5 cm lower, and the soles lie flat."""
    _, _, _, _, q_srdf = configured_model(_talos_nominal())
    standing = {"joints": {"regex": ["leg_(left|right)_[1-6]_joint"]},
                "base_height": float(q_srdf[2]) - 0.05, "tolerance": 1e-10, "max_iterations": 50}
    cfg = _talos_nominal(standing=standing, align_feet_to_ground=False)
    report = check_robot(cfg, tolerances())
    assert report.ok, report.problems
    assert report.nominal_source == "standing"
    model, _, _, _, q = configured_model(cfg)
    assert q[2] == pytest.approx(q_srdf[2] - 0.05)
    assert _joint(model, q, "arm_left_1_joint") == _joint(model, q_srdf, "arm_left_1_joint")
