"""wbto.results: every built result loads as a frame whose columns match the saved arrays; bad
files are named; the docs example runs."""
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

import wbto.results as R

ROOT = Path(__file__).resolve().parents[1]
BUILD = ROOT / "build" / "ci" / "work"  # the CI profile, built by `make check` before the tests


@pytest.fixture(scope="module")
def build():
    if not (BUILD / "data" / "solutions").is_dir():
        pytest.skip("no CI build in build/ci/work: run `make check` first (CI does)")
    return BUILD


def test_every_solution_is_a_row(build):
    runs = R.runs(build)
    files = sorted(p for p in (build / "data" / "solutions").glob("*/*/*.json")
                   if not p.name.endswith(".failed.json"))
    assert len(runs) == len(files) > 0
    for _, row in runs.iterrows():
        meta = json.loads((build / row["file"]).read_text())
        assert row["status"] == meta["status"] and row["iterations"] == meta["iterations"]
        assert row["task_achieved"] == meta["task_achieved"]
        assert row["excess.joint_velocity"] == meta["limit_excess"]["joint_velocity"]["max"]
        assert row["violation.torque"] == meta["max_violation"]["torque"]
    assert set(runs["solver"]) == {"penalty", "constrained"}


def test_every_trajectory_matches_its_npz(build):
    for row in R.runs(build).itertuples():
        tr = R.trajectory(build, row.robot, row.experiment, row.solver)
        z = np.load(build / row.file.replace(".json", ".npz"))
        joints = json.loads((build / row.file).read_text())["actuated_joints"]
        nu = len(joints)
        np.testing.assert_array_equal(tr.index.to_numpy(), z["t"])
        np.testing.assert_array_equal(tr[[f"q.{j}" for j in joints]].to_numpy(),
                                      z["xs"][:, 7:7 + nu])
        np.testing.assert_array_equal(tr[[f"v.{j}" for j in joints]].to_numpy(),
                                      z["xs"][:, 7 + nu + 6:])
        np.testing.assert_array_equal(tr[[f"tau.{j}" for j in joints]].to_numpy()[:-1], z["us"])
        assert np.isnan(tr[f"tau.{joints[0]}"].iloc[-1])
        np.testing.assert_array_equal(tr[[f"wrench_left.{c}" for c in R.WRENCH]].to_numpy()[:-1],
                                      z["wrench_left"])
        np.testing.assert_array_equal(tr[["com.x", "com.y", "com.z"]].to_numpy(), z["com"])
        np.testing.assert_array_equal(tr["contact_right"].to_numpy()[:-1], z["in_contact_right"])
        assert (tr[f"tau_limit.{joints[0]}"] == z["tau_limit"][0]).all()
        assert set(tr.columns) <= set(tr.attrs["units"]) | {"knot", "knot_kind", "contact_left",
                                                            "contact_right"}


def test_every_validation_loads(build):
    table = R.validations(build)
    files = sorted((build / "data" / "validation").glob("*/*/*/*.json"))
    assert len(table) == len(files) > 0
    for row in table.itertuples():
        meta = json.loads((build / row.file).read_text())
        assert row.upright == meta["upright"] and row.joint_rmse == meta["joint_rmse"]["overall"]
        vt = R.validation_trajectory(build, row.robot, row.experiment, row.solver,
                                     row.controller)
        z = np.load(build / row.file.replace(".json", ".npz"))
        np.testing.assert_array_equal(vt.index.to_numpy(), z["t"])
        first = meta["actuated_joints"][0]
        np.testing.assert_array_equal(vt[f"q_sim.{first}"].to_numpy(), z["q_sim"][:, 0])
    # the push study of the CI profile: wbc in the hold
    assert table.loc[table.controller == "wbc", "push_hold"].notna().all()


def copy_solution(build, tmp_path):
    src = build / "data" / "solutions" / "talos" / "jump_vertical"
    dst = tmp_path / "data" / "solutions" / "talos" / "jump_vertical"
    dst.mkdir(parents=True)
    for name in ("penalty.json", "penalty.npz"):
        (dst / name).write_bytes((src / name).read_bytes())
    return dst


def test_a_broken_file_is_named(build, tmp_path):
    dst = copy_solution(build, tmp_path)
    (dst / "penalty.npz").write_bytes(b"truncated")
    with pytest.raises(R.ResultError, match=re.escape(str(dst / "penalty.npz"))):
        R.trajectory(tmp_path, "talos", "jump_vertical", "penalty")
    meta = json.loads((dst / "penalty.json").read_text())
    del meta["iterations"]
    (dst / "penalty.json").write_text(json.dumps(meta))
    with pytest.raises(R.ResultError, match=r"penalty.json: missing keys \['iterations'\]"):
        R.runs(tmp_path)


def test_a_wrong_shape_is_named(build, tmp_path):
    dst = copy_solution(build, tmp_path)
    z = dict(np.load(dst / "penalty.npz"))
    z["us"] = z["us"][:-1]
    np.savez(dst / "penalty.npz", **z)
    with pytest.raises(R.ResultError, match="do not match"):
        R.trajectory(tmp_path, "talos", "jump_vertical", "penalty")


def test_the_docs_example_runs(build, tmp_path, monkeypatch):
    text = (ROOT / "docs" / "analysing-results.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2
    monkeypatch.chdir(tmp_path)
    scope = {}
    code = "\n".join(blocks).replace('root = "build/ci/work"', f"root = {str(build)!r}")
    exec(compile(code, "docs/analysing-results.md", "exec"), scope)  # noqa: S102
    assert (tmp_path / "knee.png").stat().st_size > 1000
    assert len(scope["ok"]) > 0 and os.fspath(scope["root"]) == str(build)
    assert "wbc" in scope["table"].columns


def test_export_writes_every_table_and_reads_back(build, tmp_path):
    written = R.export(build, tmp_path / "exports")
    runs = R.runs(build)
    assert written[str(tmp_path / "exports" / "runs.csv")] == len(runs)
    import pandas as pd

    back = pd.read_csv(tmp_path / "exports" / "runs.csv")
    assert back["status"].tolist() == runs["status"].tolist()
    row = runs.iloc[0]
    path = tmp_path / "exports" / "trajectories" / row.robot / row.experiment / f"{row.solver}.csv"
    table = pd.read_csv(path, index_col="t")
    tr = R.trajectory(build, row.robot, row.experiment, row.solver)
    np.testing.assert_allclose(table.filter(like="q.").to_numpy(),
                               tr.filter(like="q.").to_numpy(), rtol=1e-9)
    units = pd.read_csv(path.with_name(f"{row.solver}.units.csv"))
    assert dict(zip(units.column, units.unit))["q." + tr.filter(like="q.").columns[0][2:]] == "rad"
    # the same inputs give the same bytes
    again = R.export(build, tmp_path / "again")
    assert len(again) == len(written)
    assert path.read_bytes() == (tmp_path / "again" / path.relative_to(tmp_path / "exports")
                                 ).read_bytes()
