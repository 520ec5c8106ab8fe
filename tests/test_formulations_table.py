"""Chapter 6 formulations table (workflow/scripts/tables/formulations_table.py) and its macros
(chapter6_macros.py) on small synthetic solution, validation and push-study JSONs: the pairing of
an executable plan with its thesis variant, each value in its formulation's column, the push
conventions of the difficulty table, a table without pairs, and the errors of a pair that the
plans contradict or whose JSONs are missing."""
from types import SimpleNamespace

import pytest

import conftest
from wbto.analysis import sidecar
from wbto.pipeline.io import write_json

PAIR = ("jump_vertical", "jump_vertical_thesis")
CONTROLLERS = ["pd", "wbc"]


@pytest.fixture(scope="module")
def table():
    return conftest.load_script("workflow/scripts/tables/formulations_table.py",
                                "wbto_table_formulations")


@pytest.fixture(scope="module")
def macros():
    return conftest.load_script("workflow/scripts/tables/chapter6_macros.py",
                                "wbto_ch6_macros_formulations")


def solution(formulation, executable):
    return {"formulation": formulation, "status": "converged",
            "executability": {"executable": executable,
                              "failed": [] if executable else ["sole_sink"]}}


def validation(upright, rmse, drift, fallen=None):
    return {"upright": upright, "fallen_at_s": fallen, "joint_rmse": {"plan": rmse,
                                                                      "overall": 9.0},
            "final_base_drift_m": drift, "sim_dt": 0.001, "hold_s": 3.0,
            "fall_thresholds": {"min_base_height_fraction": 0.7, "max_tilt_deg": 30.0}}


def push(case, value):
    return {"upper": 1.0, "tolerance": 0.02,
            "results": {"hold": {"case": case, "largest_survived": value,
                                 "push": {"duration_s": 0.1, "delay_s": 0.5}},
                        "double_support": {"case": "not_applicable"}}}


# (robot, experiment) -> solution; (robot, experiment, controller) -> validation, push study.
# The thesis's plan fails the flat-foot check and falls with pd at 2.345 s; wbc survives the
# largest push tried on it and falls unpushed on the executable plan.
SOLUTIONS = {("talos", PAIR[0]): solution("executable", True),
             ("talos", PAIR[1]): solution("thesis", False)}
RUNS = {("talos", PAIR[0], "pd"): (validation(True, 0.0131, 0.0305), None),
        ("talos", PAIR[1], "pd"): (validation(False, 0.0111, 2.0158, fallen=2.345), None),
        ("talos", PAIR[0], "wbc"): (validation(True, 0.0102, 0.0122),
                                    push("falls_unpushed", None)),
        ("talos", PAIR[1], "wbc"): (validation(True, 0.0055, 0.0014),
                                    push("survives_upper", 1.0))}


def write_tree(root, solutions=SOLUTIONS, runs=RUNS, solver="penalty"):
    """The JSONs under ``root`` as the workflow lays them out; the rule's input lists."""
    paths = {"solutions": [], "validations": [], "pushes": []}
    for (robot, experiment), meta in solutions.items():
        path = root / "solutions" / robot / experiment / f"{solver}.json"
        write_json(path, meta)
        paths["solutions"].append(str(path))
    for (robot, experiment, controller), (meta, study) in runs.items():
        path = root / "validation" / robot / experiment / solver / f"{controller}.json"
        write_json(path, meta)
        paths["validations"].append(str(path))
        if study is not None:
            path = root / "pushes" / robot / experiment / solver / f"{controller}.json"
            write_json(path, study)
            paths["pushes"].append(str(path))
    return paths


def job(tmp_path, paths, pairs=(PAIR,), controllers=CONTROLLERS, push_controllers=("wbc",)):
    return SimpleNamespace(
        input=SimpleNamespace(**paths),
        params=SimpleNamespace(robots=["talos"], pairs=[list(p) for p in pairs],
                               solver="penalty", controllers=list(controllers),
                               push_controllers=list(push_controllers)),
        output=SimpleNamespace(tex=str(tmp_path / "t.tex"), csv=str(tmp_path / "t.csv")))


def tex_rows(path) -> list:
    """The body rows of a generated table, as lists of cells."""
    lines = path.read_text().split("\n")
    body = lines[lines.index("\\midrule") + 1:lines.index("\\bottomrule")]
    return [[c.strip() for c in line.rstrip("\\ ").split("&")] for line in body]


def test_cells_of_each_formulation(table, tmp_path):
    table.main(job(tmp_path, write_tree(tmp_path / "data")))
    header, *rows = sidecar.read_csv(tmp_path / "t.csv")
    assert header[:3] == ["robot", "motion", "controller"]
    assert header[3:8] == [f"thesis: {c}" for c in table.CELLS]
    assert header[8:] == [f"executable: {c}" for c in table.CELLS]
    cells = {r[2]: dict(zip(header, r)) for r in rows}
    assert [r[:3] for r in rows] == [["talos", "jump_vertical", "pd"],
                                     ["talos", "jump_vertical", "wbc"]]
    pd_, wbc = cells["pd"], cells["wbc"]
    # the fall of the thesis's plan in the thesis's column, not in the executable one
    assert float(pd_["thesis: upright / fell (s)"]) == pytest.approx(2.345)
    assert pd_["executable: upright / fell (s)"] == "yes"
    assert pd_["thesis: flat feet"] == "False" and pd_["executable: flat feet"] == "True"
    # RMSE over the plan (not 'overall'); drift in mm, none for the fallen run
    assert float(pd_["thesis: RMSE (rad)"]) == pytest.approx(0.0111)
    assert float(pd_["executable: drift (mm)"]) == pytest.approx(30.5)
    assert pd_["thesis: drift (mm)"] == ""
    # pushes: pd not studied; wbc '>=1' (survives the largest push tried) and '0' (falls
    # without one), each under its own formulation
    assert pd_["thesis: push (BW)"] == "" and pd_["executable: push (BW)"] == ""
    assert wbc["thesis: push (BW)"] == ">=1" and wbc["executable: push (BW)"] == "0"
    tex = (tmp_path / "t.tex").read_text()
    assert "\\label{tab:formulations}" in tex and "\\texttt{penalty}" in tex
    assert "\\multicolumn{5}{c}{thesis} & \\multicolumn{5}{c}{executable}" in tex
    body = tex_rows(tmp_path / "t.tex")
    assert body[0] == ["talos", "\\texttt{jump\\_vertical}", "pd", "no", "2.35", "0.011", "--",
                       "--", "yes", "yes", "0.013", "30.5", "--"]
    assert body[1][7] == "$\\geq$1" and body[1][12] == "0"


def test_rebuild_is_byte_identical(table, tmp_path):
    paths = write_tree(tmp_path / "data")
    table.main(job(tmp_path / "a", paths))
    table.main(job(tmp_path / "b", paths))
    for name in ("t.tex", "t.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_no_pairs_gives_an_empty_table(table, tmp_path):
    table.main(job(tmp_path, write_tree(tmp_path / "data"), pairs=()))
    assert len(sidecar.read_csv(tmp_path / "t.csv")) == 1  # the header only
    assert tex_rows(tmp_path / "t.tex") == []
    assert "No motion of this build has both formulations." in (tmp_path / "t.tex").read_text()


def test_a_pair_the_plans_contradict_stops(table, tmp_path):
    """(thesis, executable) in the wrong order, or a 'thesis' plan solved as executable."""
    paths = write_tree(tmp_path / "data")
    with pytest.raises(ValueError, match="jump_vertical_thesis/penalty is a plan of the "
                                         "formulation 'thesis'"):
        table.main(job(tmp_path, paths, pairs=[PAIR[::-1]]))
    solutions = dict(SOLUTIONS)
    solutions[("talos", PAIR[1])] = solution("executable", True)
    with pytest.raises(ValueError, match="takes it as 'thesis'"):
        table.main(job(tmp_path, write_tree(tmp_path / "other", solutions)))


def test_a_missing_json_stops_with_its_name(table, tmp_path):
    runs = {k: v for k, v in RUNS.items() if k != ("talos", PAIR[1], "pd")}
    with pytest.raises(ValueError, match="no validation JSON of "
                                         "talos/jump_vertical_thesis/penalty/pd"):
        table.main(job(tmp_path, write_tree(tmp_path / "data", runs=runs)))
    paths = write_tree(tmp_path / "more")
    paths["pushes"] = paths["pushes"][:1]
    with pytest.raises(ValueError, match="no push-study JSON"):
        table.main(job(tmp_path, paths))


def test_macros_count_upright_runs_per_formulation(macros, tmp_path):
    """\\wbto{all}{thesis|executable}{controller}{upright|runs} over the paired motions only (an
    unpaired experiment's fall is not counted)."""
    runs = dict(RUNS)
    runs[("talos", "jump_forward", "pd")] = (validation(False, 0.02, 1.0, fallen=1.0), None)
    paths = write_tree(tmp_path / "data", runs=runs)
    smk = SimpleNamespace(
        input=SimpleNamespace(validations=paths["validations"], pushes=paths["pushes"],
                              get=lambda k, d=None: paths["pushes"] if k == "pushes" else d),
        params=SimpleNamespace(controllers=["pd", "feedback", "wbc"], pairs=[list(PAIR)]),
        output=SimpleNamespace(tex=str(tmp_path / "m.tex"), csv=str(tmp_path / "m.csv")))
    macros.main(smk)
    cells = {tuple(r[:4]): r[4] for r in sidecar.read_csv(tmp_path / "m.csv")}
    assert cells[("all", "thesis", "pd", "upright")] == "0"
    assert cells[("all", "thesis", "pd", "runs")] == "1"
    assert cells[("all", "executable", "pd", "upright")] == "1"
    assert cells[("all", "executable", "pd", "runs")] == "1"
    assert cells[("all", "thesis", "wbc", "upright")] == "1"
    assert cells[("all", "executable", "feedback", "runs")] == "0"
    assert cells[("all", "formulations", "settings", "pairs")] == "1"
    assert cells[("all", "all", "pd", "runs")] == "3"  # every run, the unpaired one too
