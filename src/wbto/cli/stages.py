"""The pipeline's stages run directly, outside the workflow (``wbto solve CONFIG --out DIR``,
``wbto simulate SOLUTION.npz``, ``wbto check SOLUTION.npz``).

Each function calls the same stage entry points as the Snakemake rules
(:mod:`wbto.pipeline.generate`, ``.solve``, ``.simulate``, ``.check``), with the stage's progress
lines turned into a bar (:class:`~wbto.cli.progress.ProgressStream`). Their files go to a folder
of the user's choosing, never into the workflow's ``data/`` (whose files Snakemake tracks).
"""
from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from .progress import ProgressStream

SOLVER_MODES = ("penalty", "constrained")


@contextlib.contextmanager
def progress_on_stderr(verbose: bool = False):
    """Route ``sys.stderr`` through a :class:`ProgressStream` for the duration."""
    real = sys.stderr
    stream = ProgressStream(real, quiet=False)
    if verbose:  # every line as printed, no bar
        yield
        return
    sys.stderr = stream
    try:
        yield
    finally:
        stream.finish()
        sys.stderr = real


def solve(root: Path, robot_cfg: Path, experiment_cfg: Path, modes, out_dir: Path,
          verbose: bool = False) -> dict:
    """Generate the problem of ``experiment_cfg`` on ``robot_cfg`` and solve it in each of
    ``modes`` (penalty before constrained: the constrained solve starts from the penalty
    solution, as in the workflow). Writes ``out_dir/problem.json`` and
    ``out_dir/{mode}.npz|json``; returns {mode: solution metadata}."""
    from wbto.pipeline import generate, solve as solve_stage

    out_dir.mkdir(parents=True, exist_ok=True)
    problem = out_dir / "problem.json"
    solvers = root / "configs" / "solvers"
    ordered = [m for m in SOLVER_MODES if m in modes]
    results = {}
    with progress_on_stderr(verbose):
        generate.run(root / "configs" / "config.yaml", robot_cfg, experiment_cfg, problem)
        for mode in ordered:
            warm = None
            if mode == "constrained" and "penalty" in results:
                warm = (out_dir / "penalty.npz", out_dir / "penalty.json")
            results[mode] = solve_stage.run(
                problem, solvers / f"{mode}.yaml", out_dir / f"{mode}.npz",
                out_dir / f"{mode}.json", warm_start_cfg_path=solvers / "penalty.yaml",
                warm_start_solution=warm)
    return results


def simulate(root: Path, solution_npz: Path, robot_cfg: Path, controller: str, out_dir: Path,
             verbose: bool = False) -> dict:
    """Track the saved plan ``solution_npz`` (its JSON beside it) with ``controller``
    (``configs/controllers/<controller>.yaml``); writes ``out_dir/<controller>.npz|json``."""
    from wbto.pipeline import simulate as simulate_stage

    controller_cfg = root / "configs" / "controllers" / f"{controller}.yaml"
    if not controller_cfg.is_file():
        known = sorted(p.stem for p in (root / "configs" / "controllers").glob("*.yaml"))
        raise ValueError(f"--controller = '{controller}': no {controller_cfg} "
                         f"(available: {', '.join(known)})")
    out_dir.mkdir(parents=True, exist_ok=True)
    with progress_on_stderr(verbose):
        return simulate_stage.run(
            solution_npz, solution_npz.with_suffix(".json"), robot_cfg, controller_cfg,
            out_dir / f"{controller}.npz", out_dir / f"{controller}.json",
            sim_cfg_path=root / "configs" / "simulation.yaml")


def check_solution(root: Path, solution_npz: Path, robot_cfg: Path, out_json: Path) -> dict:
    """The physics check (Newton-Euler residual in MuJoCo) of one saved plan -> ``out_json``."""
    from wbto.pipeline import check

    out_json.parent.mkdir(parents=True, exist_ok=True)
    return check.run(solution_npz, solution_npz.with_suffix(".json"), robot_cfg, out_json,
                     root / "configs" / "simulation.yaml")
