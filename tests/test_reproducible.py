"""Same inputs, byte-identical results: a short jump built twice, in two folders, in two
processes with different hash seeds, through every stage (generate, both solver modes, MuJoCo
validation, physics check). Run times go to their own timing files, which may differ."""
import hashlib
import os
import subprocess
import sys
import textwrap

import yaml

from conftest import ROOT, write_short_jump

BUILD = textwrap.dedent("""
    import sys
    from pathlib import Path
    from wbto.pipeline import check, generate, simulate, solve
    cfg, exp, pen, con = (Path(a) for a in sys.argv[1:5])
    generate.run(cfg / "config.yaml", cfg / "robots/talos.yaml", exp, "data/problem.json")
    solve.run("data/problem.json", pen, "data/penalty.npz", "data/penalty.json",
              timing_json="logs/solve_penalty.json")
    solve.run("data/problem.json", con, "data/constrained.npz", "data/constrained.json",
              warm_start_solution=("data/penalty.npz", "data/penalty.json"),
              timing_json="logs/solve_constrained.json")
    simulate.run("data/penalty.npz", "data/penalty.json", cfg / "robots/talos.yaml",
                 cfg / "controllers/pd.yaml", "data/pd.npz", "data/pd.json",
                 sim_cfg_path=sys.argv[5], timing_json="logs/simulate.json")
    simulate.run("data/penalty.npz", "data/penalty.json", cfg / "robots/talos.yaml",
                 cfg / "controllers/wbc.yaml", "data/wbc.npz", "data/wbc.json",
                 sim_cfg_path=sys.argv[5])
    check.run("data/constrained.npz", "data/constrained.json", cfg / "robots/talos.yaml",
              "data/check.json")
""")


def short_jump(tmp_path):
    """The short jump of the fast pipeline tests (conftest), both solver modes, a 0.2 s hold."""
    exp, solvers = write_short_jump(tmp_path)
    sim = dict(yaml.safe_load((ROOT / "configs/simulation.yaml").read_text()), hold_s=0.2)
    (tmp_path / "simulation.yaml").write_text(yaml.safe_dump(sim))
    return exp, solvers, tmp_path / "simulation.yaml"


def digests(folder):
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted((folder / "data").rglob("*")) if p.is_file()}


def test_two_builds_in_two_folders_are_byte_identical(tmp_path):
    exp, solvers, sim = short_jump(tmp_path)
    results = []
    for name, seed in (("first", "0"), ("second folder", "12345")):
        folder = tmp_path / name
        (folder / "data").mkdir(parents=True)
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-c", BUILD, str(ROOT / "configs"), str(exp),
                        str(solvers["penalty"]), str(solvers["constrained"]), str(sim)],
                       cwd=folder, env=env, check=True, capture_output=True)
        results.append(digests(folder))
        assert (folder / "logs/solve_penalty.json").is_file()
    assert len(results[0]) == 14  # problem, 2 solutions (+ .valid/ copies), pd and wbc npz+json,
    # check
    assert results[0] == results[1]
