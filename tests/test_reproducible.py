"""Same inputs, byte-identical results: a short jump built twice, in two folders, in two
processes with different hash seeds, through every stage (generate, both solver modes, MuJoCo
validation, physics check). Run times go to their own timing files, which may differ."""
import hashlib
import os
import subprocess
import sys
import textwrap

import yaml

from conftest import ROOT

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
    check.run("data/constrained.npz", "data/constrained.json", cfg / "robots/talos.yaml",
              "data/check.json")
""")


def short_jump(tmp_path):
    """The vertical jump cut to 0.15 s ground, a 3 cm flight, the touchdown, 0.05 s standing."""
    exp = yaml.safe_load((ROOT / "configs/experiments/jump_vertical.yaml").read_text())
    ground, flight, touchdown, _, standing = exp["phases"]
    exp["jump"]["height"] = 0.03
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                     dict(standing, duration=0.05)]
    path = tmp_path / "jump_vertical.yaml"
    path.write_text(yaml.safe_dump(exp))
    solvers = {}
    for mode in ("penalty", "constrained"):
        cfg = dict(yaml.safe_load((ROOT / f"configs/solvers/{mode}.yaml").read_text()),
                   verbose=False, max_iterations=100)
        solvers[mode] = tmp_path / f"{mode}.yaml"
        solvers[mode].write_text(yaml.safe_dump(cfg))
    sim = dict(yaml.safe_load((ROOT / "configs/simulation.yaml").read_text()), hold_s=0.2)
    (tmp_path / "simulation.yaml").write_text(yaml.safe_dump(sim))
    return path, solvers, tmp_path / "simulation.yaml"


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
    assert len(results[0]) == 12  # problem, 2 solutions (+ .valid/ copies), pd npz+json, check
    assert results[0] == results[1]
