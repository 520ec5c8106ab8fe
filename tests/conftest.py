"""Shared fixtures: robots and problem descriptions from the project's own configs."""
import os

# One BLAS thread, as every workflow job has it (Snakefile), set before numpy is imported: the
# constrained solves differ bit-wise with OpenBLAS's default thread count (measured: the
# certified-infeasible jump of tests/test_infeasibility_jump.py ends `diverged` with 2 threads),
# and the solves in new processes (solve_in_new_process) inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import copy  # noqa: E402
import hashlib
import importlib.util
import json
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

# ProxQP's build is chosen by the first `import proxsuite` of the process: wbto.solvers.qp_backend
# pins the scalar (bitwise reproducible) one, as every workflow process has it. Imported before
# any test module, so that a test importing proxsuite itself does not get the AVX build for the
# whole session (measured: it did, and the constrained solves inside pytest then differed
# bit-wise from the same solves in a fresh process).
import wbto.solvers.qp_backend  # noqa: F401, E402

from wbto.pipeline.generate import describe
from wbto.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]


def load_script(path: str, name: str):
    """The workflow script at ``path`` (relative to the project root) imported as module
    ``name`` (its ``if "snakemake" in globals()`` entry point does not run)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def config(kind: str, name: str) -> dict:
    """A shipped config as a standalone mapping: an experiment's ``extends`` resolved (and
    dropped, so that the mapping can be written anywhere as a config of its own)."""
    path = ROOT / "configs" / kind / f"{name}.yaml"
    if kind == "experiments":
        from wbto.config.validate import read_experiment
        cfg = read_experiment(path)
        cfg.pop("extends", None)
        return cfg
    return yaml.safe_load(path.read_text())


def one_experiment_project(tmp_path, exp):
    """A configs/ folder with Talos and one experiment ``exp``; returns config.yaml."""
    cfg = tmp_path / "configs"
    for kind in ("robots", "experiments", "solvers"):
        (cfg / kind).mkdir(parents=True, exist_ok=True)
    (cfg / "robots/talos.yaml").write_text((ROOT / "configs/robots/talos.yaml").read_text())
    (cfg / "solvers/penalty.yaml").write_text((ROOT / "configs/solvers/penalty.yaml").read_text())
    (cfg / "experiments" / f"{exp['id']}.yaml").write_text(yaml.safe_dump(exp))
    project = {"robots": ["talos"], "experiments": [exp["id"]], "solvers": ["penalty"],
               "controllers": [], "paths": {"configs": str(cfg)}}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(project))
    return tmp_path / "config.yaml"


@pytest.fixture(scope="session")
def talos():
    return load_robot(config("robots", "talos"), "arms_free")


@pytest.fixture(scope="session")
def jump_cfg():
    return config("experiments", "jump_vertical")


def write_short_jump(folder: Path, modes=("penalty", "constrained"), height: float = 0.03,
                     experiment: str = "jump_vertical_thesis"):
    """A short Talos-sized vertical jump for fast pipeline tests, written into ``folder``:
    0.15 s ground, a ``height`` flight, the touchdown, 0.05 s recovery (about 1 s to solve);
    solver configs of ``modes`` quiet and capped at 100 iterations. ``experiment``: the config
    it is cut from (default: the thesis's formulation, whose numbers the tests measured; its id
    written as jump_vertical). Returns (experiment path, {mode: solver config path})."""
    exp = config("experiments", experiment)
    exp["id"] = "jump_vertical"
    ground, flight, touchdown, recovery = exp["phases"][:4]
    exp["jump"]["height"] = height
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                     dict(recovery, duration=0.05)]
    path = folder / "jump_vertical.yaml"
    path.write_text(yaml.safe_dump(exp))
    solvers = {}
    for mode in modes:
        solvers[mode] = folder / f"{mode}.yaml"
        solvers[mode].write_text(yaml.safe_dump(dict(config("solvers", mode), verbose=False,
                                                     max_iterations=100)))
    return path, solvers


# ------------------------------------------------------------------ velocity-limited short jump

VELOCITY_SCALES = (0.1, 0.7, 0.8, 1.0)


def velocity_limited_description(joint_position: bool = False) -> dict:
    """The short Talos vertical jump (0.15 s ground, 3 cm flight, touchdown, 0.05 s recovery;
    37 knots) with the torque box and the joint velocity limits applied as hard rows (penalty
    weight 100 in mode penalty): the problem of tests/test_infeasibility_jump.py; with
    ``joint_position`` the joint position limits as well (as the sweeps apply them). Cut from the
    thesis's formulation (jump_vertical_thesis, its id written as jump_vertical)."""
    exp = config("experiments", "jump_vertical_thesis")
    exp["id"] = "jump_vertical"
    ground, flight, touchdown, recovery = exp["phases"][:4]
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown, dict(recovery, duration=0.05)]
    exp["jump"]["height"] = 0.03
    exp["applied_limits"] = ["torque"] + ["joint_position"] * joint_position + ["joint_velocity"]
    exp["weights"]["joint_limit_penalty"] = 100.0
    return describe(config("robots", "talos"), exp)


def scaled(desc: dict, scale: float) -> dict:
    """The description with every joint velocity row's bounds multiplied by ``scale``."""
    desc = copy.deepcopy(desc)
    n = 0
    for knot in desc["knots"]:
        for term in knot["terms"]:
            if term.get("kind") == "joint_velocity":
                act = term["activation"]
                act["lower"] = [scale * v for v in act["lower"]]
                act["upper"] = [scale * v for v in act["upper"]]
                n += 1
    assert n > 0
    return desc


def solve_velocity_limited(base: dict, scale: float, folder: Path,
                           algorithm: str | None = None, sweep: dict | None = None,
                           **settings) -> SimpleNamespace:
    """``base`` (:func:`velocity_limited_description`) at ``scale`` of the velocity limits,
    solved in mode constrained (a new penalty warm start, at most 100 stagewise iterations,
    ``globalisation: none``: the verdicts, not the AL phase, are tested; ``algorithm``: that of
    configs/solvers/constrained.yaml unless given; ``sweep``: the description's sweep block, as
    a sweep point has it; ``settings``: more top-level solver keys) through the pipeline
    stage ``solve.run``: problem JSON, solver config, solution npz + JSON in ``folder``.

    ``solve.run`` returns only the metadata; the solver's own result is needed as well, so
    ``solve.solve_description`` is wrapped for the call by a pass-through that records what
    the real function returns (nothing else is changed). Returns meta (the JSON read back from
    disk), robot, problem, result."""
    from wbto.analysis.io import load_json
    from wbto.pipeline import solve
    from wbto.pipeline.io import write_json

    folder.mkdir(parents=True, exist_ok=True)
    cfg = dict(config("solvers", "constrained"), verbose=False, max_iterations=100,
               globalisation={"method": "none"})
    if algorithm:
        cfg["algorithm"] = algorithm
    cfg.update(settings)
    (folder / "constrained.yaml").write_text(yaml.safe_dump(cfg))
    desc = scaled(base, scale)
    if sweep:
        desc["sweep"] = sweep
    desc["provenance"] = {"config_sha256": f"scale-{scale}"}
    write_json(folder / f"{scale}.json", desc)
    real, returned = solve.solve_description, []

    def recorded(*args, **kwargs):
        returned.append(real(*args, **kwargs))
        return returned[-1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(solve, "solve_description", recorded)
        solve.run(folder / f"{scale}.json", folder / "constrained.yaml", folder / f"{scale}.npz",
                  folder / f"{scale}.sol.json")
    (robot, problem, result), = returned
    return SimpleNamespace(meta=load_json(folder / f"{scale}.sol.json"), robot=robot,
                           problem=problem, result=result)


NEW_PROCESS = textwrap.dedent("""
    import pickle, sys
    from pathlib import Path
    sys.path.insert(0, sys.argv[1])
    from conftest import solve_velocity_limited, velocity_limited_description
    scale, folder = float(sys.argv[2]), Path(sys.argv[4])
    s = solve_velocity_limited(velocity_limited_description(sys.argv[3] == "1"), scale, folder)
    (folder / f"{scale}.result.pickle").write_bytes(pickle.dumps(s.result))
""")


def solve_in_new_process(scale: float, folder: Path, joint_position: bool = False,
                         hash_seed: str = "1") -> SimpleNamespace:
    """:func:`solve_velocity_limited` of :func:`velocity_limited_description` at ``scale`` in a
    new Python process with ``PYTHONHASHSEED=hash_seed``, as the workflow runs a solve (the
    result of a solve in a long-lived process, after other solves, can differ bit-wise: the
    infeasible one at 0.1 measured so inside pytest). The solver's result comes back pickled;
    the problem is rebuilt here from the problem JSON as solve_description builds it. Returns
    desc, meta (solution JSON), robot, problem, result, digest (:func:`solve_digest`),
    hash_seed and the folder."""
    from wbto.analysis.io import load_json
    from wbto.problems import build_problem

    folder.mkdir(parents=True, exist_ok=True)
    out = subprocess.run([sys.executable, "-c", NEW_PROCESS, str(ROOT / "tests"), repr(scale),
                          str(int(joint_position)), str(folder)],
                         env=dict(os.environ, PYTHONHASHSEED=hash_seed), cwd=ROOT,
                         capture_output=True, text=True)
    if out.returncode:
        raise RuntimeError(f"the solve at scale {scale} failed:\n{out.stderr[-5000:]}")
    result = pickle.loads((folder / f"{scale}.result.pickle").read_bytes())
    desc = load_json(folder / f"{scale}.json")
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    problem = build_problem(desc, robot, roles=("cost",), constraint_roles=("penalty",))
    return SimpleNamespace(desc=desc, meta=load_json(folder / f"{scale}.sol.json"), robot=robot,
                           problem=problem, result=result, digest=solve_digest(result),
                           hash_seed=hash_seed, folder=folder)


def solve_digest(result) -> str:
    """One JSON line that fixes a constrained solve bit for bit: status, cost (hex), SHA-256 of
    the trajectory's bytes and of the iteration log (history, minimum-violation report without
    its run time, AL phase summary)."""
    h = hashlib.sha256()
    for a in list(result.xs) + list(result.us):
        h.update(np.ascontiguousarray(a, float).tobytes())
    feas = getattr(result, "feasibility", None)
    log = json.dumps([result.history, feas and {k: v for k, v in feas.items() if k != "time_s"},
                      result.warm_start.get("al_phase")], sort_keys=True)
    return json.dumps({"status": result.status, "cost": result.cost.hex(), "traj": h.hexdigest(),
                       "log": hashlib.sha256(log.encode()).hexdigest()})


@pytest.fixture(scope="session")
def velocity_limited_jump(tmp_path_factory):
    """The velocity-limited short Talos jump solved once per scale and session, each solve in a
    new process (:func:`solve_in_new_process`, PYTHONHASHSEED=1): ``velocity_limited_jump(scale)``
    solves :func:`velocity_limited_description` at ``scale`` (0.1: certified infeasible;
    0.7 ... 1.0: feasible) on first use (about 45 s at 0.1, 60 s at 0.7, a few s at 0.8 and 1.0)
    and returns the same namespace afterwards; ``joint_position=True``: the variant with the
    joint position limits applied too (a separate solve). Used by
    tests/test_infeasibility_jump.py (VELOCITY_SCALES: the solver's results),
    tests/test_boundary.py (0.1, and 1.0 with the joint position limits: the solution JSONs
    through the verdicts and the hard-limit table) and tests/test_reproducible_constrained.py
    (0.1: against the same solve in a process with another hash seed)."""
    folder = tmp_path_factory.mktemp("velocity_limited_jump")
    solved = {}

    def get(scale: float, joint_position: bool = False) -> SimpleNamespace:
        key = (scale, joint_position)
        if key not in solved:
            solved[key] = solve_in_new_process(
                scale, folder / ("with_joint_position" if joint_position else "velocity"),
                joint_position)
        return solved[key]
    return get
