"""Chapter 6 macros (workflow/scripts/tables/chapter6_macros.py) and the push figure's reading
of the push-study JSONs: every quoted number comes from the validation and push JSONs."""
from types import SimpleNamespace

import pytest

import conftest
from wbto.analysis import sidecar
from wbto.analysis.io import load_json
from wbto.pipeline.io import write_json


@pytest.fixture(scope="module")
def macros():
    return conftest.load_script("workflow/scripts/tables/chapter6_macros.py", "wbto_ch6_macros")


def validation(upright, rmse, drift, fallen=None, hold=3.0):
    return {"upright": upright, "fallen_at_s": fallen, "joint_rmse": {"plan": rmse},
            "final_base_drift_m": drift, "sim_dt": 0.001, "hold_s": hold,
            "fall_thresholds": {"min_base_height_fraction": 0.7, "max_tilt_deg": 30.0}}


def push(hold_case, hold_value, ds_case="not_applicable", ds_value=None):
    def result(case, value):
        return {"case": case, "largest_survived": value,
                "push": {"duration_s": 0.1, "delay_s": 0.5}}
    return {"upper": 1.0, "tolerance": 0.02,
            "results": {"hold": result(hold_case, hold_value),
                        "double_support": result(ds_case, ds_value)}}


def test_run_and_controller_values(macros):
    up = validation(True, 0.0123, 0.0041)
    fell = validation(False, 0.05, 1.2, fallen=2.345)
    v = macros.run_values(up, push("bracketed", 0.34))
    assert v == {"upright": "yes", "rmse": "0.012", "driftmm": "4.1", "pushhold": "0.34",
                 "pushdoublesupport": "--"}
    v = macros.run_values(fell, push("falls_unpushed", None, "survives_upper", 1.0))
    assert v["upright"] == "fell at 2.35\\,s" and v["driftmm"] == "--"
    assert (v["pushhold"], v["pushdoublesupport"]) == ("0.00", "1.00+")
    s = macros.controller_values([(up, push("bracketed", 0.34)), (fell, push("falls_unpushed",
                                                                             None)),
                                  (validation(True, 0.02, 0.0061), None)])
    assert (s["runs"], s["upright"], s["fallen"], s["pushruns"]) == ("3", "2", "1", "2")
    assert s["medianrmse"] == "0.020" and s["mediandriftmm"] == "5.1"
    assert s["medianpushhold"] == "0.17"  # median of 0.34 and 0 (falls unpushed)


def test_main_writes_macros_and_csv(macros, tmp_path):
    """The rule's script end to end on a small tree of JSONs: per-run, per-controller and
    settings values; a setting that differs between runs is '--', not one of them."""
    runs = {("talos", "jump_vertical", "pd"): (validation(True, 0.01, 0.002), push("bracketed",
                                                                                  0.5)),
            ("talos", "jump_vertical", "wbc"): (validation(True, 0.004, 0.001),
                                                push("survives_upper", 1.0)),
            ("rh5", "walk_static", "pd"): (validation(False, 0.08, 2.0, fallen=4.0, hold=2.0),
                                           push("falls_unpushed", None, "falls_unpushed"))}
    validations, pushes = [], []
    for (robot, experiment, controller), (meta, study) in runs.items():
        v = tmp_path / "validation" / robot / experiment / "penalty" / f"{controller}.json"
        p = tmp_path / "pushes" / robot / experiment / "penalty" / f"{controller}.json"
        write_json(v, meta)
        write_json(p, study)
        validations.append(str(v))
        pushes.append(str(p))
    smk = SimpleNamespace(input=SimpleNamespace(validations=validations, pushes=pushes,
                                                get=lambda k, d=None: pushes if k == "pushes"
                                                else d),
                          params=SimpleNamespace(controllers=["pd", "feedback", "wbc"]),
                          output=SimpleNamespace(tex=str(tmp_path / "m.tex"),
                                                 csv=str(tmp_path / "m.csv")))
    macros.main(smk)
    cells = {tuple(r[:4]): r[4] for r in sidecar.read_csv(tmp_path / "m.csv")}
    assert cells[("talos", "jump_vertical", "wbc", "pushhold")] == "1.00+"
    assert cells[("rh5", "walk_static", "pd", "upright")] == "fell at 4.00\\,s"
    assert cells[("all", "all", "pd", "upright")] == "1"
    assert cells[("all", "all", "pd", "runs")] == "2"
    assert cells[("all", "all", "feedback", "runs")] == "0"
    assert cells[("all", "simulation", "settings", "ratekhz")] == "1"
    assert cells[("all", "simulation", "settings", "holds")] == "--"  # 3 s and 2 s
    assert cells[("all", "simulation", "settings", "falltiltdeg")] == "30"
    assert cells[("all", "pushes", "settings", "durations")] == "0.1"
    tex = (tmp_path / "m.tex").read_text()
    assert "\\csname wbto@all@all@wbc@medianpushhold\\endcsname{1.00}" in tex
    assert load_json(tmp_path / "validation/talos/jump_vertical/penalty/pd.json")["upright"]
