"""Contact admissibility of a plan (wbto.analysis.admissibility): the wrench cone of a flat
sole against the cone its corner forces span, and each condition on plans built to pass or fail
it by a known amount."""
import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import nnls

from wbto.analysis.admissibility import (CHECKS, contact_admissibility, contact_phases,
                                         summary, wrench_rows)
from wbto.residuals import yaw_matrix

MU, X, Y = 0.7, 0.1, 0.05


def corner_generators(mu, half_length, half_width) -> np.ndarray:
    """(6, 16): the wrenches (about the sole centre) of the friction pyramid's edges at each of
    the four corners of the sole."""
    out = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            p = np.array([sx * half_length, sy * half_width, 0.0])
            for dx, dy in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
                f = np.array([dx * mu, dy * mu, 1.0])
                out.append(np.concatenate([f, np.cross(p, f)]))
    return np.array(out).T


def admissible(rows) -> bool:
    return (rows["normal_force"] <= 1e-12 and rows["friction"] <= 1e-12
            and rows["yaw_moment"] <= 1e-12
            and (np.isnan(rows["cop_margin"]) or rows["cop_margin"] >= -1e-12))


def test_conditions_are_the_wrench_cone_of_the_sole():
    G = corner_generators(MU, X, Y)
    rng = np.random.default_rng(0)
    inside = outside = 0
    for i in range(3000):
        if i % 2:  # a sum of corner forces: inside, often on a face
            w = G @ (rng.exponential(size=16) * (rng.random(16) < 0.6))
        else:
            w = rng.normal(size=6)
            w[2] = 3.0 * abs(w[2])
            w[3:] *= 0.1
        residual = nnls(G, w)[1]
        in_cone = residual < 1e-9 * max(1.0, np.linalg.norm(w))
        assert admissible(wrench_rows(w, MU, X, Y)) == in_cone, w
        inside += in_cone
        outside += not in_cone
    assert inside > 1000 and outside > 500  # both sides are exercised


def test_yaw_matrix_rows_match_the_closed_form():
    """The 8 rows against Caron, Pham, Nakamura (ICRA 2015) eq. 14 written out."""
    A = yaw_matrix(MU, X, Y)
    rng = np.random.default_rng(1)
    for _ in range(200):
        fx, fy, fz, tx, ty, tz = w = rng.normal(size=6)
        lo = -MU * (X + Y) * fz + abs(Y * fx - MU * tx) + abs(X * fy - MU * ty)
        hi = MU * (X + Y) * fz - abs(Y * fx + MU * tx) - abs(X * fy + MU * ty)
        assert (A @ w).max() == pytest.approx(max(lo - tz, tz - hi), abs=1e-12)


def test_contact_phases():
    assert contact_phases([True, True, False, False, True, False, True]) == [(0, 1), (4, 4),
                                                                              (6, 6)]
    assert contact_phases([False, False]) == []


def standing_plan(robot, N=20):
    """The nominal posture held for N knots, both soles in contact, each carrying half the
    weight at its centre."""
    x = robot.x_nominal
    w = np.zeros((N, 6))
    w[:, 2] = 0.5 * robot.mass * 9.81
    arrays = {"xs": np.tile(x, (N + 1, 1)), "knot_kind": np.array(["contact"] * N)}
    for foot in robot.feet:
        arrays[f"wrench_{foot}"] = w.copy()
        arrays[f"in_contact_{foot}"] = np.ones(N, bool)
    return arrays


def test_standing_plan_is_executable(talos):
    report = contact_admissibility(talos, standing_plan(talos))
    assert report["executable"] and report["failed"] == []
    assert set(report["checks"]) == set(CHECKS)
    s = summary(report)
    assert s["sink_mm"] == pytest.approx(0.0, abs=1e-9)
    # the CoP at the sole centre: its margin is half the sole width
    assert s["cop_margin_mm"] == pytest.approx(1e3 * 0.5 * talos.feet["left"].width)


def test_each_condition_fails_by_its_amount(talos):
    arrays = standing_plan(talos)
    # the base (and so both soles) 0.8 mm lower from knot 10 on: both soles sink by 0.8 mm
    arrays["xs"][10:, 2] -= 8e-4
    # a tangential force beyond the pyramid at knot 3 of the left foot
    arrays["wrench_left"][3, 0] = MU * arrays["wrench_left"][3, 2] + 5.0
    # the right CoP 1 cm beyond the toe at knot 5
    fz = arrays["wrench_right"][5, 2]
    arrays["wrench_right"][5, 4] = -(0.5 * talos.feet["right"].length + 0.01) * fz
    # the first actuated joint 0.02 rad beyond its upper limit at knot 7
    lo, hi = talos.position_limits
    arrays["xs"][7, 7] = hi[0] + 0.02
    report = contact_admissibility(talos, arrays)
    c = report["checks"]
    assert not report["executable"]
    assert {"sole_sink", "friction", "cop", "joint_range"} <= set(report["failed"])
    # (the nominal soles are tilted by 1.7e-3 rad: a vertical 0.8 mm is 0.8 mm along the normal
    # to 1.5e-6)
    assert c["sole_sink"]["value"] == pytest.approx(8e-4, rel=1e-5)
    assert c["sole_sink"]["knot"] >= 10 and c["sole_sink"]["phase_first_knot"] == 0
    assert c["friction"]["value"] == pytest.approx(5.0) and c["friction"]["knot"] == 3
    assert c["friction"]["foot"] == "left"
    assert c["cop"]["value"] == pytest.approx(-0.01) and c["cop"]["foot"] == "right"
    assert c["joint_range"]["value"] == pytest.approx(-0.02)
    assert c["joint_range"]["joint"] == talos.actuated_joints[0]


def test_a_turned_sole_fails_the_rotation(talos):
    arrays = standing_plan(talos)
    q = arrays["xs"][:, :talos.model.nq]
    # the base turned by 0.2 deg about the vertical from knot 12: both soles turn with it
    R = pin.utils.rpyToMatrix(0.0, 0.0, np.radians(0.2))
    for k in range(12, len(q)):
        quat = pin.Quaternion(R @ pin.Quaternion(q[k, 3:7]).matrix())
        q[k, 3:7] = quat.coeffs()
    arrays["xs"][:, :talos.model.nq] = q
    report = contact_admissibility(talos, arrays)
    assert "sole_rotation" in report["failed"]
    assert report["checks"]["sole_rotation"]["value"] == pytest.approx(0.2, rel=1e-6)


def solved_short_jump(folder, thesis: bool) -> dict:
    """The solution JSON of a short Talos jump (10 cm high, conftest.write_short_jump) in mode
    penalty, in the default formulation or, with ``thesis``, in the thesis's (the overrides of
    configs/experiments/jump_vertical_thesis.yaml)."""
    import yaml

    from conftest import ROOT, write_short_jump
    from wbto.pipeline import generate, solve

    cfg = ROOT / "configs"
    exp, solvers = write_short_jump(folder, modes=("penalty",), height=0.10,
                                    experiment="jump_vertical_thesis" if thesis
                                    else "jump_vertical")
    # (the default formulation's short jump takes about 150 Box-FDDP iterations)
    solver = yaml.safe_load(solvers["penalty"].read_text())
    solvers["penalty"].write_text(yaml.safe_dump(dict(solver, max_iterations=500)))
    generate.run(cfg / "config.yaml", cfg / "robots/talos.yaml", exp, folder / "problem.json")
    solve.run(folder / "problem.json", solvers["penalty"], folder / "sol.npz",
              folder / "sol.json")
    return json.loads((folder / "sol.json").read_text())


def test_a_jump_with_the_thesis_gains_is_not_executable(tmp_path):
    """The solve stage writes the report into the solution JSON, and a short Talos jump with
    the thesis's Baumgarte gains (0, 100) and 10 ms knots sinks its soles by more than 0.5 mm
    (the first knot after the touchdown moves them by dt^2 Jdot v), which `make check` fails
    (check.yaml requires `sole_sink` of a default plan). The check stage's report is the same."""
    import importlib.util

    from conftest import ROOT
    from wbto.pipeline import check

    meta = solved_short_jump(tmp_path, thesis=True)
    assert meta["status"] == "converged" and meta["task_achieved"] is True
    assert meta["formulation"] == "thesis"
    report = meta["executability"]
    assert report["executable"] is False and "sole_sink" in report["failed"]
    sink = report["checks"]["sole_sink"]
    assert sink["value"] > 5e-4 and sink["knot"] > sink["phase_first_knot"] > 0  # after landing
    spec = importlib.util.spec_from_file_location("ci_check", ROOT / "workflow/ci/check.py")
    ci = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ci)
    as_default = dict(meta, formulation="executable")
    assert ci.check_executability("sol.json", as_default, {"required": ["sole_sink"]})
    assert ci.check_executability("sol.json", meta, {"thesis_fails": ["sole_sink"]}) == []
    result = check.run(tmp_path / "sol.npz", tmp_path / "sol.json", ROOT / "configs/robots/talos.yaml",
                       tmp_path / "check.json")
    assert result["passed"] is True  # the dynamics hold: a separate verdict
    assert result["executability"] == report


def test_the_default_jump_is_executable(tmp_path):
    """The same jump in the default formulation (Baumgarte position gain, 1 ms knots around the
    touchdown and the take-off, the yaw-moment bounds, the joint range) passes every condition."""
    meta = solved_short_jump(tmp_path, thesis=False)
    assert meta["status"] == "converged" and meta["task_achieved"] is True
    assert meta["formulation"] == "executable"
    assert meta["executability"]["executable"] is True, meta["executability"]["failed"]
    assert meta["executability"]["checks"]["sole_sink"]["value"] < 5e-4
