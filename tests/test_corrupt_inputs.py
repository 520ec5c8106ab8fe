"""A corrupt stage input ends a workflow script with one line naming the file and the command
that rebuilds it (no traceback), and `make verify` lists it."""
import json

import numpy as np
import pytest

from conftest import ROOT
from wbto.analysis.io import CorruptInput, load_json, load_npz, logged
from wbto.pipeline import simulate, verify


def solution_pair(folder):
    folder.mkdir(parents=True)
    npz, meta = folder / "penalty.npz", folder / "penalty.json"
    np.savez_compressed(npz, t=np.zeros(3), xs=np.zeros((3, 4)), us=np.zeros((2, 1)),
                        K=np.zeros((2, 1, 2)), knot_kind=np.array(["contact"] * 2),
                        com=np.zeros((3, 3)))
    meta.write_text(json.dumps({"knots": 2, "status": "converged",
                                "robot": {"name": "talos", "reduction": "arms_free"}}))
    return npz, meta


def test_truncated_npz_is_a_one_line_error_with_the_rebuild_command(tmp_path, capfd):
    npz, meta = solution_pair(tmp_path / "data/solutions/talos/jump_vertical")
    npz.write_bytes(npz.read_bytes()[:40])  # truncated by an interrupted copy
    log = tmp_path / "simulate.log"
    with pytest.raises(SystemExit) as stop:
        with logged(log):
            simulate.run(npz, meta, ROOT / "configs/robots/talos.yaml",
                         ROOT / "configs/controllers/pd.yaml", tmp_path / "o.npz",
                         tmp_path / "o.json")
    assert stop.value.code == 1
    text = log.read_text()
    assert "Traceback" not in text
    assert f"{npz} is corrupt or truncated" in text
    assert f".venv/bin/snakemake --cores 2 --force {npz} {meta} && make" in text
    assert "corrupt or truncated" in capfd.readouterr().err


def test_loaders_raise_corrupt_input(tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text("{ not json")
    with pytest.raises(CorruptInput, match="x.json is corrupt or truncated"):
        load_json(bad)
    bad_npz = tmp_path / "x.npz"
    bad_npz.write_bytes(b"PK\x03\x04 garbage")
    with pytest.raises(CorruptInput, match="x.npz is corrupt or truncated"):
        load_npz(bad_npz)


def test_verify_lists_what_to_rebuild(tmp_path, monkeypatch, capsys):
    npz, meta = solution_pair(tmp_path / "data/solutions/talos/jump_vertical")
    monkeypatch.chdir(tmp_path)
    assert verify.main() == 0
    npz.write_bytes(b"")
    assert verify.main() == 1
    out = capsys.readouterr().out
    assert "not a readable npz" in out
    assert (f".venv/bin/snakemake --cores 2 --force {meta.relative_to(tmp_path)} "
            f"{npz.relative_to(tmp_path)} && make") in out
    meta.write_text(json.dumps({"knots": 5, "status": "converged"}))
    solution_pair(tmp_path / "fresh")
    (tmp_path / "fresh/penalty.npz").replace(npz)
    assert verify.main() == 1
    assert "but data/solutions/talos/jump_vertical/penalty.json says 5 knots" in \
        capsys.readouterr().out
