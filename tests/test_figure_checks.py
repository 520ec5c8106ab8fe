"""The CI figure checks (workflow/ci/check.py) catch a tampered number, table cell or image.

Fast: no solving, no Snakemake; sidecars, CSVs and PNGs are made in tmp_path.
"""
import json
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from conftest import load_script  # noqa: E402
from wbto.analysis import sidecar  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def check():
    return load_script("workflow/ci/check.py", "wbto_ci_check")


def _sidecar(path, peak=123.456789):
    sidecar.write(path, {"figure": "joint_torques",
                         "plan": {"status": "converged", "task_achieved": None, "ok": True},
                         "joints": {"knee": {"min": -peak, "max": peak, "limit_crossings": 0}},
                         "touchdown_times_s": [0.74]})


def _build(tmp_path, name):
    work = tmp_path / name
    _sidecar(work / "figures/chapter5/talos/jump_vertical/joint_torques.json")
    sidecar.write_csv(work / "thesis/generated/chapter3/modes_table.csv",
                      ["robot", "cost", "cop"], [["talos", "12.345", "$1.2 \\times 10^{-3}$"]])
    return work


def test_rounding_is_byte_stable(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    sidecar.write(a, {"x": 0.1 + 0.2, "y": np.float32(1 / 3), "z": [np.nan, np.inf, 7]})
    sidecar.write(b, {"x": 0.3, "y": 0.33333334, "z": [None, "inf", 7]})
    assert a.read_bytes() == b.read_bytes()
    assert json.loads(a.read_text())["x"] == 0.3


def test_plan_warning():
    assert sidecar.plan_warning({"status": "converged"}) == ""
    assert sidecar.plan_warning({"status": "converged", "task_achieved": True}) == ""
    assert "NOT CONVERGED: max_iterations" in sidecar.plan_warning({"status": "max_iterations"})
    text = sidecar.plan_warning({"status": "converged", "task_achieved": False,
                                 "task_errors": {"apex": 0.02}}, "penalty")
    assert "penalty" in text and "TASK NOT ACHIEVED" in text and "apex" in text


def test_numbers_pass_and_fail_on_tampering(tmp_path, check):
    expected = _build(tmp_path, "expected")
    work = _build(tmp_path, "work")
    assert check.check_numbers(work, expected, {"rtol": 1e-2, "atol": 1e-6}) == []
    # a change within the tolerance passes
    _sidecar(work / "figures/chapter5/talos/jump_vertical/joint_torques.json", 123.5)
    assert check.check_numbers(work, expected, {"rtol": 1e-2, "atol": 1e-6}) == []
    # a tampered figure number fails, naming the file and the key
    _sidecar(work / "figures/chapter5/talos/jump_vertical/joint_torques.json", 150.0)
    failures = check.check_numbers(work, expected, {"rtol": 1e-2, "atol": 1e-6})
    assert failures and all("joint_torques.json" in f for f in failures)
    assert any("/joints/knee/max" in f for f in failures)
    # a tampered table cell (scientific notation) fails
    _sidecar(work / "figures/chapter5/talos/jump_vertical/joint_torques.json")
    sidecar.write_csv(work / "thesis/generated/chapter3/modes_table.csv",
                      ["robot", "cost", "cop"], [["talos", "12.345", "$1.5 \\times 10^{-3}$"]])
    failures = check.check_numbers(work, expected, {"rtol": 1e-2, "atol": 1e-6})
    assert len(failures) == 1 and "modes_table.csv" in failures[0]


def test_numbers_missing_and_unexpected(tmp_path, check):
    expected = _build(tmp_path, "expected")
    work = _build(tmp_path, "work")
    extra = work / "figures/chapter5/talos/jump_vertical/stability.json"
    sidecar.write(extra, {"figure": "stability"})
    (work / "thesis/generated/chapter3/modes_table.csv").unlink()
    failures = check.check_numbers(work, expected, {})
    assert any("stability.json: no expected values" in f for f in failures)
    assert any("modes_table.csv: expected" in f and "not built" in f for f in failures)
    # a robot that is not on this machine is not checked
    assert check.check_numbers(work, expected, {}, skip_robots=("talos",)) == [
        f for f in failures if "talos" not in f]


def test_status_change_fails(check):
    diffs = check.compare_values({"plan": {"status": "converged"}},
                                 {"plan": {"status": "max_iterations"}})
    assert diffs == ["/plan/status: expected 'converged', got 'max_iterations'"]


def _figure(path, bump=0.0):
    fig, ax = plt.subplots(figsize=(3, 2), dpi=40)
    t = np.linspace(0, 1, 50)
    ax.plot(t, np.sin(6 * t) + bump * (t > 0.5))
    ax.set_title("talos jump_vertical: joint torques")
    fig.savefig(path, dpi=40)
    plt.close(fig)


def test_iteration_columns_and_round_off_forces(check):
    """Cells of a `column_rtol` column (numbers inside the text too) get that tolerance, the
    other cells keep the default one; `key_atol` keys get an absolute tolerance."""
    expected = [["robot", "iter.", "cost"], ["talos", "410", "1334.2"],
                ["talos", "6 (+410)", "1334.3"]]
    machine = [["robot", "iter.", "cost"], ["talos", "367", "1334.2"],
               ["talos", "6 (+367)", "1334.3"]]
    assert check.compare_rows(expected, machine, 1e-2, 1e-6, {"iter.": 0.25}) == []
    assert len(check.compare_rows(expected, machine, 1e-2, 1e-6)) == 2
    far = [machine[0], ["talos", "250", "1334.2"], ["talos", "6 (+410)", "1400"]]
    assert len(check.compare_rows(expected, far, 1e-2, 1e-6, {"iter.": 0.25})) == 2
    text = [machine[0], machine[1], ["talos", "6 [+367]", "1334.3"]]
    assert len(check.compare_rows(expected, text, 1e-2, 1e-6, {"iter.": 0.25})) == 1
    macros = [["talos", "jump_vertical", "penalty", "iterations", "410"],
              ["talos", "jump_vertical", "penalty", "peakgrf", "2000"]]
    other = [["talos", "jump_vertical", "penalty", "iterations", "367"],
             ["talos", "jump_vertical", "penalty", "peakgrf", "2100"]]
    assert len(check.compare_rows(macros, other, 1e-2, 1e-6, row_rtol={"iterations": 0.25})) == 1
    wrench = {"feet": {"right": {"Fy": {"max": -0.0258}, "Fz": {"max": 900.0}}}}
    noisy = {"feet": {"right": {"Fy": {"max": -0.0253}, "Fz": {"max": 900.0}}}}
    assert check.compare_values(wrench, noisy, key_atol={"Fy": 0.05}) == []
    assert len(check.compare_values(wrench, noisy)) == 1
    heavy = {"feet": {"right": {"Fy": {"max": -0.0253}, "Fz": {"max": 880.0}}}}
    assert len(check.compare_values(wrench, heavy, key_atol={"Fy": 0.05})) == 1


def test_image_comparison_fails_on_tampered_png(tmp_path, check):
    baseline, same, tampered = tmp_path / "base.png", tmp_path / "same.png", tmp_path / "bad.png"
    _figure(baseline)
    _figure(same)
    _figure(tampered, bump=0.8)
    assert check.compare_png(baseline, same, 3.0) is None
    problem = check.compare_png(baseline, tampered, 3.0)
    assert problem and problem.startswith("RMS")
    assert (tmp_path / "bad-failed-diff.png").exists()
    assert "no baseline" in check.compare_png(tmp_path / "missing.png", same, 3.0)


@pytest.mark.skipif(shutil.which("pdftoppm") is None, reason="pdftoppm not installed")
def test_rendered_pdf_against_baseline(tmp_path, check):
    pdf = tmp_path / "work/figures/chapter5/talos/jump_vertical/joint_torques.pdf"
    pdf.parent.mkdir(parents=True)
    _figure(pdf)
    cfg = {"dpi": 30, "tol": 3.0, "baselines": ["chapter5/talos/jump_vertical/joint_torques.pdf"]}
    baselines = tmp_path / "baselines"
    assert check.check_images(tmp_path / "work", tmp_path / "png", baselines, cfg,
                              update=True) == []
    assert check.check_images(tmp_path / "work", tmp_path / "png", baselines, cfg) == []
    _figure(pdf, bump=0.8)
    failures = check.check_images(tmp_path / "work", tmp_path / "png", baselines, cfg)
    assert len(failures) == 1 and "RMS" in failures[0]


def test_plan_checks(check):
    cfg = {"status": ["converged"], "max_violation": {"penalty": {"cop": 0.05}},
           "touchdown": {"max_height_m": 1e-3, "max_placement_error_m": 5e-3},
           "final_state": {"max_abs_velocity": 0.05}}
    good = {"status": "converged", "solver": "penalty", "max_violation": {"cop": 0.01},
            "physics_check": {"passed": True},
            "touchdown": [{"feet": {"left": {"height_m": 1e-6, "placement_error_m": 1e-6}}}],
            "final_state": {"max_abs_velocity": 1e-3}}
    assert check.check_plan("p.json", good, cfg) == []
    bad = json.loads(json.dumps(good))
    bad.update(status="max_iterations", task_achieved=False, max_violation={"cop": 0.2},
               physics_check={"passed": False})
    bad["touchdown"][0]["feet"]["left"]["height_m"] = 0.01
    text = "\n".join(check.check_plan("p.json", bad, cfg))
    for word in ("status max_iterations", "task not achieved", "max_violation.cop",
                 "physics_check", "touchdown sole height"):
        assert word in text


def test_thesis_log(check):
    log = "\n".join([
        "LaTeX Warning: Reference `fig:cop-region:rh5' on page 7 undefined on input line 4.",
        "wbto: figure chapter4/rh5/walk_static/joint_states.pdf was not built, skipped",
        "wbto: figure chapter5/talos/jump_vertical/joint_states.pdf was not built, skippe",
        "d",
        "Overfull \\hbox (3.1pt too wide) in paragraph at lines 1--2",
        "LaTeX Warning: There were undefined references."])
    cfg = {"overfull_budget": 0, "allowed_missing": ["chapter4/*"]}
    failures, report = check.check_thesis(log, cfg, True, "with RH5")
    assert report["undefined_references"] == ["fig:cop-region:rh5"]
    assert "chapter5/talos/jump_vertical/joint_states.pdf" in report["skipped"]
    assert len(failures) == 3  # reference, skipped figure, overfull box
    clean = "wbto: figure chapter4/rh5/walk_static/joint_states.pdf was not built, skipped"
    assert check.check_thesis(clean, cfg, True, "with RH5")[0] == []


def test_executability_gate(check):
    """`make check` fails a plan whose soles sink by more than the limit when the CI config
    requires `sole_sink` (a plan with the thesis's Baumgarte gains: RH5's jumps sink 2 mm)."""
    ok = {"ok": True, "value": 1e-4, "unit": "m", "limit": 5e-4, "knot": 3, "foot": "left"}
    sunk = dict(ok, ok=False, value=2.05e-3, knot=76)
    meta = {"executability": {"executable": False, "failed": ["sole_sink"],
                              "checks": {"sole_sink": sunk, "sole_slip": ok}}}
    assert check.check_executability("p.json", meta, None) == []
    assert check.check_executability("p.json", meta, {"required": ["sole_slip"]}) == []
    failures = check.check_executability("p.json", meta, {"required": ["sole_sink"]})
    assert len(failures) == 1 and "sole_sink 0.00205 m" in failures[0]
    assert "knot 76" in failures[0]
    assert "no executability report" in check.check_executability("p.json", {},
                                                                  {"required": ["sole_sink"]})[0]
