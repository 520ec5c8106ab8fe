"""Robot-file defects found and mended before any solve (the robot config's ``model_fixes``):

* link inertias that MuJoCo refuses are named, every link at once, by ``wbto robot check`` and
  the configuration check, with the ``model_fixes`` key that mends them;
* ``inertia: balance``, ``min_inertia`` and ``min_mass`` mend the URDF text that both
  Pinocchio and MuJoCo parse: their mass matrices agree, the problem description records it;
* URDF ``<mimic>`` equalities of a joint that the reduction locks are dropped from MuJoCo.
"""
import copy
import json
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yaml

from wbto.cli import main
from wbto.config.validate import ConfigError, check, check_robot_model, load_config, read_yaml
from wbto.robots import fixes, load_robot
from wbto.robots.check import check_robot, format_report
from wbto.robots.loader import example_robot_data_dir, full_model, model_fix_records
from wbto.simulation import StateMap, build_model
from wbto.simulation.mjcf import MimicJointError

ROOT = Path(__file__).resolve().parents[1]
ENV = "WBTO_TEST_FIXES_DIR"
FIXES = {"inertia": "balance", "min_inertia": 1.0e-4, "min_mass": 0.05}


def inertial(mass, ixx, iyy, izz, ixy=0.0, ixz=0.0, iyz=0.0, xyz="0 0 0", rpy="0 0 0"):
    return (f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" ixz="{ixz}" '
            f'iyz="{iyz}"/></inertial>')


def revolute(name, parent, child, xyz, axis="0 1 0"):
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>'
            f'<limit lower="-2" upper="2" effort="100" velocity="10"/></joint>')


def fixed(name, parent, child, xyz):
    return (f'<joint name="{name}" type="fixed"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/></joint>')


# A biped of 6 joints with four defects: l_thigh breaks A + B >= C (a full tensor in a rotated
# inertial frame), l_shank is a point mass that a joint moves, r_shank has no <inertial> at all
# (a self-closing link) and r_foot a rotational inertia without a mass. l_toe and r_toe are
# frames (mass 0, zero tensor, fixed joints): not defects. A comment holds a stale l_thigh.
BIPED = f"""<?xml version="1.0" encoding="utf-8"?>
<robot name="biped">
  <link name="pelvis">{inertial(6.0, 0.05, 0.04, 0.03, 0.001, -0.002, 0.0015, "0.01 0 0.05",
                                "0.1 0.2 0.3")}</link>
  <!-- <link name="l_thigh"><inertial><mass value="9"/></inertial></link> -->
  {revolute("l_hip", "pelvis", "l_thigh", "0 0.1 -0.1")}
  <link name="l_thigh">
    {inertial(2.0, 0.001, 0.02, 0.0012, 0.0002, 0.0001, -0.0003, "0.01 0 -0.2", "0.3 -0.2 0.1")}
  </link>
  {revolute("l_knee", "l_thigh", "l_shank", "0 0 -0.4")}
  <link name="l_shank">{inertial(1.5, 0, 0, 0, xyz="0.02 0 -0.2")}</link>
  {revolute("l_ankle", "l_shank", "l_foot", "0 0 -0.4")}
  <link name="l_foot">{inertial(0.8, 0.001, 0.003, 0.003, xyz="0.03 0 -0.03")}</link>
  {fixed("l_toe_joint", "l_foot", "l_toe", "0.1 0 -0.05")}
  <link name="l_toe"><inertial><mass value="0"/>
    <inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  {revolute("r_hip", "pelvis", "r_thigh", "0 -0.1 -0.1")}
  <link name="r_thigh">{inertial(2.0, 0.02, 0.02, 0.003, xyz="0.01 0 -0.2")}</link>
  {revolute("r_knee", "r_thigh", "r_shank", "0 0 -0.4")}
  <link name="r_shank"/>
  {revolute("r_ankle", "r_shank", "r_foot", "0 0 -0.4")}
  <link name="r_foot">{inertial(0.0, 0.001, 0.003, 0.003, xyz="0.03 0 -0.03")}</link>
  {fixed("r_toe_joint", "r_foot", "r_toe", "0.1 0 -0.05")}
  <link name="r_toe"/>
</robot>
"""
JOINTS = ["l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle"]


def biped_cfg(tmp_path, monkeypatch, model_fixes=None, text=BIPED):
    (tmp_path / "biped.urdf").write_text(text)
    monkeypatch.setenv(ENV, str(tmp_path))
    cfg = {"name": "biped", "source": "directory", "dir_env": ENV,
           "default_dir": "no/such/folder", "urdf": "biped.urdf",
           "nominal": {"base_position": [0.0, 0.0, 1.0], "align_feet_to_ground": True},
           "feet": {side: {"frame": f"{side}_sole", "link": f"{side[0]}_foot",
                           "translation": [0.0, 0.0, -0.05], "rpy": [0.0, 0.0, 0.0]}
                    for side in ("left", "right")},
           "sole": {"length": 0.2, "width": 0.1}, "friction_coefficient": 0.7,
           "reductions": {"legs": JOINTS, "left_leg": ["l_hip", "l_knee", "l_ankle"]}}
    if model_fixes is not None:
        cfg["model_fixes"] = model_fixes
    return check(cfg, "robot", "biped.yaml")


def tolerances():
    return read_yaml(ROOT / "configs" / "config.yaml")["robot_check"]


def by_key(problems):
    return {key: message for key, message in problems}


# ---------------------------------------------------------------- the defects, every link

def test_the_defects_of_the_urdf_are_named_link_by_link(tmp_path, monkeypatch):
    cfg = biped_cfg(tmp_path, monkeypatch)
    model, urdf, _ = full_model(cfg)
    defects = fixes.inertia_defects(urdf.read_text(), {"legs": set(JOINTS)})
    assert sorted((d["link"], d["fix"]) for d in defects) == [
        ("l_shank", "min_inertia"), ("l_thigh", "balance"), ("r_foot", "min_mass"),
        ("r_shank", "min_inertia"), ("r_shank", "min_mass")]
    # a joint that the reduction locks welds the links: r_shank rides on r_foot's mass and
    # l_shank on l_foot's inertia; the tensors stay defects
    locked = fixes.inertia_defects(urdf.read_text(), {"hips": {"l_hip", "r_hip"}})
    assert sorted((d["link"], d["fix"]) for d in locked) == [("l_thigh", "balance"),
                                                            ("r_foot", "min_mass")]


def test_robot_check_names_every_bad_link_and_the_key(tmp_path, monkeypatch, capsys):
    cfg = biped_cfg(tmp_path, monkeypatch)
    report = check_robot(cfg, tolerances())
    assert not report.ok and report.model_fixes == []
    problems = by_key(report.problems)
    assert set(problems) == {"model_fixes.inertia", "model_fixes.min_inertia",
                             "model_fixes.min_mass"}
    assert "l_thigh" in problems["model_fixes.inertia"]
    assert "A + B < C" in problems["model_fixes.inertia"]
    assert "inertia: balance" in problems["model_fixes.inertia"]
    assert "l_shank" in problems["model_fixes.min_inertia"]
    assert "r_shank" in problems["model_fixes.min_inertia"]
    assert "r_shank" in problems["model_fixes.min_mass"]
    assert "r_foot" in problems["model_fixes.min_mass"]
    assert "l_toe" not in str(report.problems) and "r_toe" not in str(report.problems)
    # MuJoCo refuses the model too (its first link only): already named, not repeated
    assert not any("MuJoCo refuses the model of reduction" in m for m in problems.values())
    text = format_report(report)
    assert "REFUSED (model_fixes.inertia)" in text and "REFUSED (model_fixes.min_mass)" in text
    # the command line: exit status 2, the key on stderr
    path = tmp_path / "biped.yaml"
    path.write_text(yaml.safe_dump(cfg))
    assert main(["-C", str(ROOT), "robot", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "model_fixes.inertia" in err and "l_thigh" in err


def test_the_configuration_check_refuses_them_with_the_same_message(tmp_path, monkeypatch):
    cfg = biped_cfg(tmp_path, monkeypatch)
    with pytest.raises(ConfigError) as err:
        check_robot_model(cfg, "biped.yaml")
    report = check_robot(cfg, tolerances())
    assert err.value.key == "model_fixes.inertia"
    assert err.value.problems == [f"{key}: {message}" for key, message in report.problems]
    fixed_cfg = biped_cfg(tmp_path, monkeypatch, FIXES)
    assert check_robot_model(fixed_cfg, "biped.yaml") is not None


def test_what_mujoco_refuses_beyond_the_link_check_is_reported_too(tmp_path, monkeypatch):
    cfg = biped_cfg(tmp_path, monkeypatch)
    monkeypatch.setattr(fixes, "inertia_defects", lambda text, reductions: [])
    problems = check_robot(cfg, tolerances()).problems
    assert [key for key, _ in problems] == ["model_fixes.inertia"] * 2  # both reductions
    assert problems[0][1] == ("biped: MuJoCo refuses the model of reduction 'legs': inertia "
                              "must satisfy A + B >= C (link l_thigh); set model_fixes: "
                              "{inertia: balance}")


def test_a_mujoco_refusal_names_the_link_and_the_key():
    message = ("Error: inertia must satisfy A + B >= C; use 'balanceinertia' to fix\n"
               "Element name 'RShoulderYawLink', id 50")
    assert fixes.mujoco_refusal(message) == ("RShoulderYawLink", ("balance",))
    link, mends = fixes.mujoco_refusal("Error: mass and inertia of moving bodies must be larger "
                                       "than mjMINVAL\nElement name 'b', id 3")
    assert link == "b" and mends == ("min_mass", "min_inertia")
    assert fixes.mujoco_refusal("Error: something else") == (None, ())


# ---------------------------------------------------------------- the mending

def test_the_fixes_mend_each_link_and_record_it(tmp_path, monkeypatch):
    cfg = biped_cfg(tmp_path, monkeypatch, FIXES)
    records = model_fix_records(cfg)
    assert [(r["link"], r["fix"]) for r in records] == [
        ("l_thigh", "balance"), ("l_shank", "min_inertia"), ("r_shank", "min_mass"),
        ("r_shank", "min_inertia"), ("r_foot", "min_mass")]
    balance = records[0]
    a, b, c = balance["before"]
    assert a <= b <= c and a + b < c
    assert balance["after"][1:] == [b, c]  # B and C kept, A raised to C - B
    assert balance["after"][0] + b >= c and balance["after"][0] == pytest.approx(c - b, 1e-15)
    assert records[1]["before"] == [0.0, 0.0, 0.0] and records[1]["after"] == [1e-4] * 3
    assert records[2]["before"] == [0.0] and records[2]["after"] == [0.05]
    # the Pinocchio model has them: a joint's inertia is its link's when no fixed link has mass
    model, _, _ = full_model(cfg)
    thigh = model.inertias[model.getJointId("l_hip")]
    assert np.allclose(np.linalg.eigvalsh(thigh.inertia), sorted(balance["after"]),
                       rtol=1e-12, atol=0)
    shank = model.inertias[model.getJointId("l_knee")]
    assert np.allclose(shank.inertia, 1e-4 * np.eye(3), rtol=0, atol=1e-18)
    assert np.allclose(shank.lever, [0.02, 0.0, -0.2])
    assert model.inertias[model.getJointId("r_ankle")].mass == 0.05
    raw = pin.buildModelFromUrdf(str(tmp_path / "biped.urdf"), pin.JointModelFreeFlyer())
    assert sum(i.mass for i in model.inertias) == pytest.approx(
        sum(i.mass for i in raw.inertias) + 0.1, abs=1e-12)
    # untouched links keep their inertias exactly
    for joint in ("r_hip", "l_ankle"):
        mine, theirs = model.inertias[model.getJointId(joint)], raw.inertias[raw.getJointId(joint)]
        assert np.array_equal(mine.inertia, theirs.inertia) and mine.mass == theirs.mass
    assert np.array_equal(model.inertias[1].inertia, raw.inertias[1].inertia)  # pelvis


def test_the_fixes_leave_a_sound_urdf_as_it_is(tmp_path, monkeypatch):
    cfg = biped_cfg(tmp_path, monkeypatch, FIXES)
    text = (tmp_path / "biped.urdf").read_text()
    links = fixes.parse_links(text)
    assert links["l_toe"].frame_only and links["r_toe"].frame_only
    sound = fixes.mend_urdf_text(text, {"inertia": "balance"}, {"legs": set()})
    assert sound[0] != text  # l_thigh only
    mended, records = fixes.mend_urdf_text(text, FIXES, {"legs": set(JOINTS)})
    again, more = fixes.mend_urdf_text(mended, FIXES, {"legs": set(JOINTS)})
    assert more == [] and again is mended  # mending twice changes nothing more
    assert "<!-- <link name=\"l_thigh\"><inertial><mass value=\"9\"/>" in mended  # comment kept
    robot = load_robot(cfg, "legs")
    assert robot.urdf_text == mended and len(robot.model_fixes) == len(records)
    plain = biped_cfg(tmp_path, monkeypatch, {"inertia": "none"})
    assert model_fix_records(plain) == [] and load_robot(plain, "legs").urdf_text is None


@pytest.mark.parametrize("moments", [[1e-3, 1.2e-3, 2e-2], [0.1, 0.3, 0.7 + 1e-17],
                                     [1e-9, 1e-9, 1.0], [0.0, 0.5, 0.5 + 1e-16]])
def test_balance_raises_the_smallest_moment_to_c_minus_b(moments):
    a, b, c = fixes._balanced(np.array(moments))
    assert (b, c) == (moments[1], moments[2])
    assert a + b >= c and a + c >= b and b + c >= a  # in floating point, as MuJoCo checks
    assert a == pytest.approx(moments[2] - moments[1], rel=1e-15, abs=1e-300)


def test_the_fixes_pass_the_robot_check_and_mujoco_builds(tmp_path, monkeypatch):
    cfg = biped_cfg(tmp_path, monkeypatch, FIXES)
    report = check_robot(cfg, tolerances())
    assert report.ok, report.problems
    assert [r["link"] for r in report.model_fixes][:2] == ["l_thigh", "l_shank"]
    text = format_report(report)
    assert "l_thigh balance:" in text and "r_shank min_mass: [0] -> [0.05] kg" in text
    assert "MuJoCo builds every reduction" in text
    # one fix missing: the check names what remains
    partial = biped_cfg(tmp_path, monkeypatch, {"inertia": "balance", "min_inertia": 1e-4})
    problems = by_key(check_robot(partial, tolerances()).problems)
    assert list(problems) == ["model_fixes.min_mass"]
    assert "r_shank" in problems["model_fixes.min_mass"]


def mass_matrix_error(robot, mj, data, pdata, smap, q) -> float:
    """Largest difference of MuJoCo's and Pinocchio's mass matrices at ``q`` (MuJoCo's mapped
    to Pinocchio's velocities), relative to the largest entry; leaves ``data`` forwarded at
    ``q`` with zero velocity."""
    data.qpos[:] = smap.qpos(q)
    data.qvel[:] = 0.0
    mujoco.mj_forward(mj.model, data)
    m_mj = np.zeros((mj.model.nv, mj.model.nv))
    mujoco.mj_fullM(mj.model, data, m_mj)
    a = smap.velocity_map(q)
    m_pin = pin.crba(robot.model, pdata, q)
    m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
    return float(np.abs(a.T @ m_mj @ a - m_pin).max() / np.abs(m_pin).max())


@pytest.mark.parametrize("reduction", ["legs", "left_leg"])
def test_pinocchio_and_mujoco_mass_matrices_agree_with_the_fixes(tmp_path, monkeypatch,
                                                                 reduction):
    robot = load_robot(biped_cfg(tmp_path, monkeypatch, FIXES), reduction)
    mj = build_model(robot, {"meshes": False})
    assert abs(mj.model.body_mass.sum() - robot.mass) < 1e-12
    data, pdata = mujoco.MjData(mj.model), robot.model.createData()
    smap = StateMap(robot, mj.model)
    rng = np.random.default_rng(5)
    postures = [robot.q_nominal] + [np.concatenate([
        rng.uniform(-1, 1, 3), pin.Quaternion(pin.SE3.Random().rotation).coeffs(),
        rng.uniform(-1.5, 1.5, robot.nu)]) for _ in range(3)]
    for q in postures:
        assert mass_matrix_error(robot, mj, data, pdata, smap, q) <= 1e-9
        g_pin = pin.computeGeneralizedGravity(robot.model, pdata, q)
        a = smap.velocity_map(q)
        assert np.abs(a.T @ data.qfrc_bias - g_pin).max() <= 1e-9 * np.abs(g_pin).max()


def test_the_description_records_the_fixes(tmp_path, monkeypatch):
    from wbto.pipeline.generate import describe

    exp = load_config(ROOT / "configs" / "experiments" / "jump_vertical.yaml", "experiment")
    talos = load_config(ROOT / "configs" / "robots" / "talos.yaml", "robot")
    assert "model_fixes" not in describe(talos, exp)["robot"]  # without the key: unchanged
    cfg = load_config(ROOT / "configs" / "robots" / "romeo.yaml", "robot")
    desc = json.loads(json.dumps(describe(cfg, exp)))  # as written and read back
    assert desc["robot"]["config"]["model_fixes"] == {"inertia": "balance"}
    assert [(r["link"], r["fix"]) for r in desc["robot"]["model_fixes"]] == [
        ("RShoulderYawLink", "balance"), ("RElbowYawLink", "balance")]
    assert desc["robot"]["model_fixes"] == model_fix_records(cfg)
    sound = copy.deepcopy(cfg)
    sound["model_fixes"] = {"inertia": "none"}
    assert describe(sound, exp)["robot"]["model_fixes"] == []  # the key, nothing mended


# ---------------------------------------------------------------- a robot of example-robot-data

def romeo_cfg(fixes_spec=None, urdf="romeo_small"):
    cfg = copy.deepcopy(load_config(ROOT / "configs" / "robots" / "romeo.yaml", "robot"))
    cfg.pop("model_fixes")
    if urdf != "romeo_small":
        cfg["urdf"], cfg["srdf"] = (f"romeo_description/urdf/{urdf}.urdf",
                                    f"romeo_description/srdf/{urdf}.srdf")
    if fixes_spec is not None:
        cfg["model_fixes"] = fixes_spec
    return cfg


def test_romeo_small_without_the_fixes_names_both_arm_links():
    report = check_robot(romeo_cfg(), tolerances())
    problems = by_key(report.problems)
    assert list(problems) == ["model_fixes.inertia"]
    assert "RShoulderYawLink" in problems["model_fixes.inertia"]
    assert "RElbowYawLink" in problems["model_fixes.inertia"]
    with pytest.raises(ValueError, match="RShoulderYawLink"):
        build_model(load_robot(romeo_cfg(), "arms_free"), {"meshes": False})


def test_romeo_small_with_balance_builds_in_mujoco():
    cfg = romeo_cfg({"inertia": "balance"})
    report = check_robot(cfg, tolerances())
    assert report.ok, report.problems
    robot = load_robot(cfg, "arms_free")
    mj = build_model(robot, {"meshes": False})
    data, pdata = mujoco.MjData(mj.model), robot.model.createData()
    smap = StateMap(robot, mj.model)
    assert mass_matrix_error(robot, mj, data, pdata, smap, robot.q_nominal) <= 1e-9


def test_the_romeo_config_passes_the_robot_check(capsys):
    assert main(["-C", str(ROOT), "robot", "check", "romeo"]) == 0
    out = capsys.readouterr().out
    assert "RShoulderYawLink balance:" in out and "RElbowYawLink balance:" in out


# ---------------------------------------------------------------- mimic joints

MIMIC = f"""<robot name="arm">
  <link name="base">{inertial(5.0, 0.05, 0.05, 0.05)}</link>
  {revolute("shoulder", "base", "upper", "0 0 0.2")}
  <link name="upper">{inertial(1.0, 0.01, 0.01, 0.002, xyz="0 0 0.1")}</link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="100" velocity="10"/>
    <mimic joint="shoulder" multiplier="0.5" offset="0.1"/></joint>
  <link name="lower">{inertial(0.5, 0.004, 0.004, 0.001, xyz="0 0 0.1")}</link>
  {fixed("foot_joint", "base", "foot", "0 0 -0.1")}
  <link name="foot">{inertial(0.2, 0.001, 0.001, 0.001)}</link>
</robot>"""


@pytest.mark.parametrize("free, mj_joints", [(["shoulder"], ["shoulder"]),
                                             (["elbow"], ["elbow"])])
def test_mimic_equalities_of_a_locked_joint_are_dropped(tmp_path, monkeypatch, free,
                                                        mj_joints):
    (tmp_path / "arm.urdf").write_text(MIMIC)
    monkeypatch.setenv(ENV, str(tmp_path))
    feet = {side: {"frame": f"{side}_sole", "link": "foot", "translation": [0, y, -0.02],
                   "rpy": [0.0, 0.0, 0.0]} for side, y in (("left", 0.1), ("right", -0.1))}
    cfg = check({"name": "arm", "source": "directory", "dir_env": ENV, "default_dir": "none",
                 "urdf": "arm.urdf", "nominal": {"joints": {"shoulder": 0.2}},
                 "feet": feet, "sole": {"length": 0.1, "width": 0.05},
                 "friction_coefficient": 0.7,
                 "reductions": {"one": free, "both": ["shoulder", "elbow"]}}, "robot", "arm")
    spec = mujoco.MjSpec.from_string((tmp_path / "arm.urdf").read_text())
    assert len(spec.equalities) == 1  # the importer makes the mimic a joint equality
    robot = load_robot(cfg, "one")
    mj = build_model(robot, {"meshes": False})
    assert mj.model.neq == 0
    assert [mujoco.mj_id2name(mj.model, mujoco.mjtObj.mjOBJ_JOINT, j)
            for j in range(1, mj.model.njnt)] == mj_joints
    # both kept free: the planner moves them independently, MuJoCo would tie them
    with pytest.raises(MimicJointError, match="reductions.both"):
        build_model(load_robot(cfg, "both"), {"meshes": False})
    problems = by_key(check_robot(cfg, {"sole_height": 1.0, "sole_tilt": 1.0,
                                        "com_margin": -10.0}).problems)
    assert "elbow" in problems["reductions.both"] and "reductions.one" not in problems


def test_romeo_with_hands_builds_without_its_finger_mimics():
    if not (example_robot_data_dir() / "romeo_description/urdf/romeo.urdf").is_file():
        pytest.skip("example-robot-data has no romeo.urdf")
    robot = load_robot(romeo_cfg(urdf="romeo"), "arms_free")
    assert "LFinger12" in robot.locked_joints
    mj = build_model(robot, {"meshes": False})
    assert mj.model.neq == 0 and mj.model.nu == robot.nu
