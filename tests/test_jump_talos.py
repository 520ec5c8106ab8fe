"""The vertical jump on Talos through the pipeline stages: generate -> JSON -> solve."""
import json

import numpy as np
import pinocchio as pin
import pytest
import yaml

import conftest
from conftest import ROOT, write_short_jump
from wbto.pipeline import generate, solve

G = 9.81


def robot_config():
    return yaml.safe_load((ROOT / "configs/robots/talos.yaml").read_text())


def solver_config():
    cfg = yaml.safe_load((ROOT / "configs/solvers/penalty.yaml").read_text())
    return dict(cfg, verbose=False)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("jump")
    cfg = ROOT / "configs"
    generate.run(cfg / "config.yaml", cfg / "robots/talos.yaml",
                 cfg / "experiments/jump_vertical.yaml", out / "problem.json")
    meta = solve.run(out / "problem.json", cfg / "solvers/penalty.yaml", out / "sol.npz",
                     out / "sol.json")
    arrays = dict(np.load(out / "sol.npz"))
    desc = json.loads((out / "problem.json").read_text())
    return desc, arrays, meta, json.loads((out / "sol.json").read_text())


def test_converges_with_closed_gaps(solved):
    _, _, meta, saved = solved
    assert meta["status"] == "converged"
    assert saved["status"] == "converged"
    assert meta["stop_criterion"]["value"] < meta["stop_criterion"]["tolerance"]
    assert meta["max_dynamics_gap"] < 1e-8
    for key in ("versions", "git_revision", "config_sha256"):
        assert key in saved
    # run times are returned (and written to the timing file in the workflow), not saved
    assert "time_per_iteration_ms" in meta and "time_per_iteration_ms" not in saved
    assert "solve_time_s" not in saved


def test_weight_is_carried_at_rest(talos, jump_cfg):
    """A jump config cut to its first (double-support) phase: the robot stays at rest and the
    summed normal force of the soles equals its weight."""
    cfg = dict(jump_cfg, phases=jump_cfg["phases"][:1])
    desc = generate.describe(robot_config(), cfg)
    robot, problem, result = solve.solve_description(desc, solver_config())
    assert result.status == "converged"
    arrays, _ = solve.results(desc, solver_config(), robot, problem, result)
    fz = arrays["wrench_left"][:, 2] + arrays["wrench_right"][:, 2]
    assert np.allclose(fz, robot.mass * G, rtol=0.01)


def test_linear_momentum_balance(solved, talos):
    """At every support knot m (a_com - g) equals the summed sole forces in the world frame,
    with a_com from the saved states (symplectic Euler: a_k = (v_k+1 - v_k) / dt)."""
    desc, arrays, _, _ = solved
    model, data = talos.model, talos.model.createData()
    nq, xs = model.nq, arrays["xs"]
    dts = np.diff(arrays["t"])  # (the knots around the touchdown and take-off are shorter)
    gravity = np.array([0.0, 0.0, -G])
    checked = 0
    for k in np.flatnonzero(arrays["knot_kind"] == "contact"):
        q, v = xs[k, :nq], xs[k, nq:]
        a = (xs[k + 1, nq:] - v) / dts[k]
        pin.centerOfMass(model, data, q, v, a)
        pin.framesForwardKinematics(model, data, q)
        force = np.zeros(3)
        for foot, spec in talos.feet.items():
            if arrays[f"in_contact_{foot}"][k]:
                force += data.oMf[spec.frame_id].rotation @ arrays[f"wrench_{foot}"][k, :3]
        assert np.allclose(talos.mass * (data.acom[0] - gravity), force, rtol=1e-6, atol=1e-6)
        checked += 1
    assert checked > 50


def test_feet_leave_the_ground_in_flight(solved):
    desc, arrays, _, _ = solved
    flight = next(p for p in desc["phases"] if p["name"] == "flight")
    ks = range(flight["first_knot"] + 1, flight["first_knot"] + flight["knots"])
    for foot in ("left", "right"):
        assert not arrays[f"in_contact_{foot}"][list(ks)].any()
        z = arrays[f"foot_{foot}"][list(ks), 2]
        assert z.max() > 0.5 * desc["experiment_config"]["jump"]["height"]
        assert z.min() > -1e-3


def test_physical_consistency_from_the_data(solved):
    """Torques inside their bounds; normal forces positive and CoP inside the sole in support."""
    desc, arrays, meta, _ = solved
    assert np.all(np.abs(arrays["us"]) <= arrays["tau_limit"] + 1e-9)
    half = 0.5 * np.array([0.20, 0.10])
    for foot in ("left", "right"):
        c = arrays[f"in_contact_{foot}"] & (arrays["knot_kind"] == "contact")
        assert np.all(arrays[f"wrench_{foot}"][c, 2] > 0.0)
        cop = arrays[f"cop_{foot}"][c]
        assert np.all(np.abs(cop) <= half + 1e-3)  # penalty mode: small violations allowed
    assert meta["max_violation"]["torque"] == 0.0


def test_same_inputs_give_the_same_files(tmp_path, jump_cfg):
    """Problem JSON and solution npz + JSON are byte-identical across runs (run times go to the
    timing file); the short jump of the fast tests."""
    cfg = ROOT / "configs"
    exp_path, _ = write_short_jump(tmp_path, modes=())
    files = []
    for i in range(2):
        generate.run(cfg / "config.yaml", cfg / "robots/talos.yaml", exp_path,
                     tmp_path / f"p{i}.json")
        solve.run(tmp_path / f"p{i}.json", cfg / "solvers/penalty.yaml", tmp_path / f"s{i}.npz",
                  tmp_path / f"s{i}.json")
        files.append(((tmp_path / f"p{i}.json").read_bytes(), (tmp_path / f"s{i}.npz").read_bytes(),
                      (tmp_path / f"s{i}.json").read_bytes()))
    assert files[0] == files[1]


def test_thesis_timing(solved):
    """0.45 s of ground knots, round(2 sqrt(2 h / g) / dt) flight knots, the touchdown impulse,
    0.25 s of recovery and the final standing phase; the thesis's formulation has 45 and 25
    knots of dt, the default splits the 3 knots before the take-off and after the touchdown into
    10 each (contact_refinement)."""
    desc, arrays, _, _ = solved
    knots = {p["name"]: p["knots"] for p in desc["phases"]}
    h, dt = desc["experiment_config"]["jump"]["height"], desc["dt"]
    t = np.asarray(arrays["t"])
    seconds = {p["name"]: t[p["first_knot"] + p["knots"]] - t[p["first_knot"]]
               for p in desc["phases"]}
    assert np.isclose(seconds["ground"], 0.45) and np.isclose(seconds["recovery"], 0.25)
    assert knots["ground"] == 45 + 27 and knots["recovery"] == 25 + 27
    assert knots["touchdown"] == 1
    assert knots["flight"] == round(2 * np.sqrt(2 * h / G) / dt) == 29
    assert list(arrays["knot_kind"]).count("impulse") == 1
    thesis = generate.describe(conftest.config("robots", "talos"),
                               conftest.config("experiments", "jump_vertical_thesis"))
    assert {p["name"]: p["knots"] for p in thesis["phases"]} == dict(
        knots, ground=45, recovery=25)


@pytest.mark.parametrize("take_off, ground", [(0, 45), (1, 45 + 9), (3, 45 + 27), (None, 72)])
def test_refinement_before_the_take_off(take_off, ground):
    """contact_refinement.take_off_knots: the last knots before the take-off split into 10 (by
    default as many as after the touchdown, 3); the phases keep their durations."""
    exp = conftest.config("experiments", "jump_vertical")
    if take_off is not None:
        exp["contact_refinement"] = dict(exp["contact_refinement"], take_off_knots=take_off)
    desc = generate.describe(conftest.config("robots", "talos"), exp)
    knots = {p["name"]: p["knots"] for p in desc["phases"]}
    assert (knots["ground"], knots["recovery"]) == (ground, 25 + 27)
    dts = [k["dt"] for k in desc["knots"] if k["kind"] != "impulse"]
    assert np.isclose(sum(dts), 0.45 + 29 * 0.01 + 0.25 + 0.30)


def test_touchdown_on_the_ground_and_plan_ends_at_rest(solved, talos):
    """Penalty formulation (thesis weight 1e8): the soles touch down within a millimetre of the
    ground at the planned placement; the last knot is a standing state, recomputed here from
    the saved arrays and compared with the JSON report."""
    _, arrays, meta, _ = solved
    (touch,) = meta["touchdown"]
    for foot in ("left", "right"):
        assert abs(touch["feet"][foot]["height_m"]) < 1e-3
        assert touch["feet"][foot]["placement_error_m"] < 1e-3
        k = touch["knot"]
        assert np.isclose(arrays[f"foot_{foot}"][k, 2], touch["feet"][foot]["height_m"])
    final = meta["final_state"]
    v_last = arrays["xs"][-1, talos.model.nq:]
    assert np.isclose(np.abs(v_last).max(), final["max_abs_velocity"])
    assert final["max_abs_velocity"] < 1e-2
    assert final["com_offset_m"] < 0.01
    assert final["cop_in_inner_half"]
    weight = talos.mass * G
    for foot in ("left", "right"):
        w = arrays[f"wrench_{foot}"][-1]
        assert np.hypot(w[0], w[1]) < 0.01 * weight
        assert np.all(np.abs(arrays[f"cop_{foot}"][-1]) <= 0.25 * np.array([0.20, 0.10]))


def test_physics_check_in_the_solution(solved):
    """The solve stage records MuJoCo's independent Newton-Euler check of the saved plan."""
    _, _, meta, _ = solved
    check = meta["physics_check"]
    assert check["passed"] and check["max_relative"] < 1e-6
    assert check["running_knots"] == meta["knots"] - 1 and check["impulse_knots"] == 1


def test_jump_characteristics_from_the_data(solved, talos):
    desc, arrays, meta, _ = solved
    jump = meta["jump"]
    assert np.isclose(jump["flight_time_s"], 29 * desc["dt"])
    feet_z = np.maximum(arrays["foot_left"][:, 2], arrays["foot_right"][:, 2])
    assert np.isclose(jump["apex_height_m"], feet_z.max())
    assert jump["apex_height_m"] > 0.8 * desc["experiment_config"]["jump"]["height"]
    running = arrays["knot_kind"] == "contact"
    fz = (arrays["wrench_left"][:, 2] + arrays["wrench_right"][:, 2])[running]
    assert np.isclose(jump["peak_vertical_grf_n"], fz.max())
    assert jump["peak_vertical_grf_bw"] > 1.5  # a jump pushes off harder than standing
