"""Chapter 4 walk figures (workflow/scripts/figures/{task_space,joint_kinematics,cop_compare}.py)
on a tiny synthetic walk: each runs, marks a plan that did not converge and writes a sidecar with
the expected keys."""
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import conftest
from wbto.analysis import plotting, sidecar

ROOT = Path(__file__).resolve().parents[1]
JOINTS = ["leg_left_1_joint", "leg_left_2_joint", "leg_right_1_joint", "torso_1_joint",
          "arm_left_1_joint"]
SOLE = {"length": 0.2, "width": 0.1}
TALOS_GROUPS = {"left leg": "leg_left_.*", "right leg": "leg_right_.*", "torso": "torso_.*"}


def load_script(name):
    return conftest.load_script(f"workflow/scripts/figures/{name}.py", f"wbto_fig_{name}")


def tiny_walk() -> tuple:
    """8 knots: double support (2), left stance with the right sole swinging (3), the right
    touchdown (impulse, zero duration), double support (2); 0.1 s apart. Wrenches: 200 N on each
    sole in contact, the left sole's CoP at (0.03, 0.01) in its sole frame, at knot 1 at (0.07, 0):
    inside the sole, outside its 50 % region."""
    kinds = np.array(["contact"] * 5 + ["impulse"] + ["contact"] * 2)
    left = np.ones(8, bool)
    right = np.array([1, 1, 0, 0, 0, 1, 1, 1], bool)
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.5, 0.6, 0.7])
    nu = len(JOINTS)
    xs = np.zeros((9, 7 + nu + 6 + nu))
    xs[:, 2], xs[:, 6] = 0.9, 1.0
    xs[:, 7:7 + nu] = 0.1 * np.sin(np.arange(9))[:, None] * np.arange(1, nu + 1)
    xs[:, 13 + nu:] = 0.2 * np.cos(np.arange(9))[:, None]
    foot_left = np.tile([0.0, 0.1, 0.0], (9, 1))
    foot_right = np.tile([0.0, -0.1, 0.0], (9, 1))
    foot_right[2:6, 0] = [0.0, 0.1, 0.2, 0.3]
    foot_right[3:5, 2] = [0.04, 0.03]
    foot_right[6:, 0] = 0.3
    wl = np.tile([0.0, 0.0, 200.0, 2.0, -6.0, 0.0], (8, 1))
    wl[1, 3:5] = [0.0, -14.0]
    wr = np.where(right[:, None], [0.0, 0.0, 200.0, 0.0, 0.0, 0.0], 0.0)
    cop_r = np.where(right[:, None], [0.0, 0.0], np.nan)
    com = np.column_stack([np.linspace(0, 0.2, 9), np.zeros(9), np.full(9, 0.85)])
    arrays = {"t": t, "xs": xs, "us": np.zeros((8, nu)), "knot_kind": kinds,
              "in_contact_left": left, "in_contact_right": right,
              "wrench_left": wl, "wrench_right": wr,
              "cop_left": np.array([[0.03, 0.01]] + [[0.07, 0.0]] + [[0.03, 0.01]] * 6),
              "cop_right": cop_r,
              "com": com, "foot_left": foot_left, "foot_right": foot_right,
              "q_lower": np.full(nu, -0.3), "q_upper": np.full(nu, 0.3),
              "v_limit": np.full(nu, 1.0), "tau_limit": np.full(nu, 100.0)}
    meta = {"robot": {"name": "talos", "reduction": "arms_free"}, "experiment": "tiny_walk",
            "solver": "constrained", "status": "max_iterations", "task_achieved": False,
            "actuated_joints": JOINTS}
    return arrays, meta


def write_solution(folder: Path) -> SimpleNamespace:
    arrays, meta = tiny_walk()
    np.savez(folder / "solution.npz", **arrays)
    (folder / "solution.json").write_text(json.dumps(meta))
    return SimpleNamespace(npz=str(folder / "solution.npz"), json=str(folder / "solution.json"))


def smk(inputs, folder: Path, name: str, **params):
    return SimpleNamespace(input=inputs, log=[str(folder / f"{name}.log")],
                           output=SimpleNamespace(pdf=str(folder / f"{name}.pdf"),
                                                  json=str(folder / f"{name}.json")),
                           params=SimpleNamespace(dpi=50, **params))


def test_task_space(tmp_path):
    load_script("task_space").main(smk(write_solution(tmp_path), tmp_path, "task_space"))
    numbers = json.loads((tmp_path / "task_space.json").read_text())
    assert (tmp_path / "task_space.pdf").read_bytes().startswith(b"%PDF")
    assert numbers["figure"] == "task_space" and numbers["plan"]["ok"] is False
    assert {"com", "com_start", "com_end", "feet", "phase_durations_s", "touchdown_s",
            "knots", "duration_s"} <= set(numbers)
    assert numbers["touchdown_s"] == [0.5]
    assert numbers["phase_durations_s"] == pytest.approx({"double": 0.4, "left": 0.3})
    right = numbers["feet"]["right"]
    assert set(right) == {"x", "z", "vx", "vz", "apex_z", "stance_speed_max", "travel_x"}
    assert right["vx"]["max"] == pytest.approx(1.0) and right["apex_z"] == pytest.approx(0.04)
    assert right["stance_speed_max"] == pytest.approx(0.0)
    assert numbers["feet"]["left"]["stance_speed_max"] == 0.0


def test_joint_kinematics(tmp_path):
    script = load_script("joint_kinematics")
    script.main(smk(write_solution(tmp_path), tmp_path, "joint_kinematics",
                    joints="torso_.*|leg_.*", groups=TALOS_GROUPS))
    numbers = json.loads((tmp_path / "joint_kinematics.json").read_text())
    assert numbers["figure"] == "joint_kinematics" and numbers["plan"]["ok"] is False
    assert numbers["groups"] == {"left leg": JOINTS[:2], "right leg": [JOINTS[2]],
                                 "torso": [JOINTS[3]]}  # the arm joint is not shown
    assert set(numbers["joints"]) == set(JOINTS[:4])
    joint = numbers["joints"]["torso_1_joint"]
    assert set(joint) == {"group", "q", "qd", "qdd", "q_limit_margin", "qd_limit_margin",
                          "q_limit_crossings", "qd_limit_crossings"}
    assert joint["q_limit_crossings"] > 0 and joint["q_limit_margin"] < 0  # 0.4 sin > 0.3
    assert {"q_limit_crossings", "qd_limit_crossings", "qdd_absmax",
            "closest_to_position_limit"} <= set(numbers)
    with pytest.raises(ValueError, match="no actuated joint"):
        script.joint_kinematics_figure(*tiny_walk(), pattern="nothing")


def test_cop_compare(tmp_path):
    script = load_script("cop_compare")
    arrays, meta = tiny_walk()
    ok_meta = dict(meta, status="converged", task_achieved=True, experiment="walk_dynamic")
    plotting.use_style()
    fig, numbers = script.cop_compare_figure([("CoP100", arrays, ok_meta, SOLE, 1.0, None),
                                              ("CoP50", arrays, meta, SOLE, 0.5, None)])
    titles = [ax.get_title() for ax in fig.axes]
    assert "NOT CONVERGED" not in titles[0] and "NOT CONVERGED" in titles[1]
    assert "ZMP inside the support polygon (margin >= 40.0 mm)" in titles[0]
    plotting.save(fig, tmp_path / "cop_compare.pdf", dpi=50)
    sidecar.write(tmp_path / "cop_compare.json", numbers)
    numbers = json.loads((tmp_path / "cop_compare.json").read_text())
    assert set(numbers["experiments"]) == {"CoP100", "CoP50"}
    full, half = numbers["experiments"]["CoP100"], numbers["experiments"]["CoP50"]
    assert {"plan", "cop_fraction", "feet", "zmp_support_polygon", "zmp_cop_regions", "zmp_x",
            "zmp_y", "contact_knots", "impulse_knots_excluded"} <= set(full)
    assert full["contact_knots"] == 7 and full["impulse_knots_excluded"] == 1
    left = full["feet"]["left"]
    assert left["cop_outside_sole_knots"] == 0 and left["footsteps"] == 1
    assert numbers["experiments"]["CoP100"]["feet"]["right"]["footsteps"] == 2
    assert full["feet"]["left"]["cop_outside_region_knots"] == 0
    assert half["feet"]["left"]["cop_outside_region_knots"] == 1
    assert half["feet"]["left"]["cop_outside_region_max_m"] == pytest.approx(0.02)
    # the ZMP: = the left CoP (0.03, 0.11) in single support (0.04 m inside the left sole); the
    # mean of the CoPs in double support, (0.165, 0.005) at the end
    assert full["zmp_x"]["max"] == pytest.approx(0.165)
    assert full["zmp_support_polygon"]["max_signed_distance_m"] == pytest.approx(-0.04)
    assert full["zmp_support_polygon"]["worst_knot"] == 2
    assert full["zmp_support_polygon"]["outside_knots"] == 0
    assert half["zmp_cop_regions"]["max_signed_distance_m"] == pytest.approx(-0.015)
