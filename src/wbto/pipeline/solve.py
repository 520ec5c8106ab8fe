"""Stage ``solve``: problem description -> solution npz + json (docs/data-format.md)."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from ..analysis.solution import (final_state_report, jump_report, kinematics, limit_excess,
                                 stability_violation, stage_wrenches, touchdown_report)
from ..config import load_config
from ..problems import build_problem, initial_guess
from ..provenance import provenance
from ..robots import load_robot
from ..solvers import BoxFDDP, SolverSettings
from ..simulation.physics_check import newton_euler_residual
from ..solvers.constrained import ConstrainedFDDP, ConstrainedSettings
from .io import write_json, write_npz

MODES = ("penalty", "constrained")
PENALTY_CONFIG = Path(__file__).resolve().parents[3] / "configs" / "solvers" / "penalty.yaml"


def load_warm_start(npz_path, json_path, desc: dict) -> dict:
    """A saved penalty solution of the same problem as warm start: {xs, us, meta}."""
    meta = json.loads(Path(json_path).read_text())
    if meta.get("problem_config_sha256") != desc["provenance"]["config_sha256"]:
        raise ValueError(f"warm start {json_path} solves another problem (config hash "
                         f"{meta.get('problem_config_sha256')} != "
                         f"{desc['provenance']['config_sha256']}): rebuild it first")
    with np.load(npz_path, allow_pickle=False) as npz:
        return {"xs": np.array(npz["xs"]), "us": np.array(npz["us"]), "meta": meta}


def solve_description(desc: dict, solver_cfg: dict, penalty_cfg: dict | None = None,
                      warm_start: dict | None = None):
    """(robot, problem, result) of a problem description in the mode ``solver_cfg['name']``.

    Mode ``penalty``: Box-FDDP with the penalised terms as costs. Mode ``constrained``: the
    penalised terms become hard constraints; the solve is warm-started by the penalty solution:
    the saved one (``warm_start``, :func:`load_warm_start`) or a new penalty solve
    (``penalty_cfg``, default ``configs/solvers/penalty.yaml``); its status and iterations are
    reported in ``result.warm_start``.
    """
    mode = solver_cfg["name"]
    if mode not in MODES:
        raise ValueError(f"solver.name: '{mode}' is not available (allowed: {list(MODES)})")
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    penalised = build_problem(desc, robot, roles=("cost", "penalty"))
    penalty_cfg = penalty_cfg or load_config(PENALTY_CONFIG, "solver")
    start = (solver_cfg if mode == "penalty" else penalty_cfg).get("initial_guess", "rollout")
    xs, us = initial_guess(desc, penalised, start)
    if mode == "penalty":
        settings = SolverSettings.from_config(solver_cfg)
        return robot, penalised, BoxFDDP(penalised, settings).solve(xs, us)
    problem = build_problem(desc, robot, roles=("cost",), constraint_roles=("penalty",))
    if warm_start is not None:
        w = warm_start["meta"]
        xs0 = list(warm_start["xs"])
        us0 = [u if st.nu else np.zeros(0) for u, st in zip(warm_start["us"], problem.stages)]
        info = {"solver": "penalty", "status": w["status"], "iterations": w["iterations"],
                "solve_time_s": w["solve_time_s"], "from_file": True}
    else:
        penalty_cfg = dict(penalty_cfg, verbose=solver_cfg.get("verbose", True))
        warm = BoxFDDP(penalised, SolverSettings.from_config(penalty_cfg)).solve(xs, us)
        xs0, us0 = warm.xs, warm.us
        info = {"solver": "penalty", "status": warm.status, "iterations": warm.iterations,
                "solve_time_s": warm.timings["total"], "from_file": False}
    result = ConstrainedFDDP(problem, ConstrainedSettings.from_config(solver_cfg)).solve(
        xs0, us0)
    result.warm_start = info
    return robot, problem, result


def results(desc, solver_cfg, robot, problem, result) -> tuple:
    """(arrays, metadata) of a solve."""
    nu, N = robot.nu, problem.horizon
    xs, us = result.xs, result.us
    kinds = [s.kind for s in problem.stages]
    t = np.concatenate([[0.0], np.cumsum([s.dt for s in problem.stages])])
    wrenches = stage_wrenches(problem, xs, us, robot.feet)
    U = np.array([u if len(u) else np.zeros(nu) for u in us])
    K = np.array([k if k.shape[0] else np.zeros((nu, problem.state.ndx)) for k in result.K])
    lo, hi = robot.position_limits
    arrays = {"t": t, "xs": np.array(xs), "us": U, "K": K, "knot_kind": np.array(kinds),
              "tau_limit": robot.torque_limits, "v_limit": robot.velocity_limits,
              "q_lower": lo, "q_upper": hi, **kinematics(robot, xs)}
    for foot, w in wrenches.items():
        arrays[f"wrench_{foot}"] = w["wrench"]
        arrays[f"cop_{foot}"] = w["cop"]
        arrays[f"in_contact_{foot}"] = w["contact"]
    exp = desc["experiment_config"]
    applied = set(exp.get("applied_limits", [])) | set(exp.get("stability", []))
    excess = limit_excess(robot, xs, us)
    stab = stability_violation(wrenches, robot, float(exp.get("cop_fraction", 1.0)),
                               float(exp.get("min_normal_force", 0.0)), kinds)
    violation = {}
    for kind in sorted(applied):
        violation[kind] = stab[kind] if kind in stab else excess[kind]["max"]
    if "cop" in violation:
        violation["cop_distance"] = stab["cop_distance"]
    iters = max(result.iterations, 1)
    timing = {k: 1e3 * v / iters for k, v in result.timings.items() if k != "total"}
    timing["total"] = 1e3 * result.timings.get("total", 0.0) / iters
    meta = {
        "status": result.status, "iterations": result.iterations, "cost": result.cost,
        "stop_criterion": {"text": result.message, "value": result.stop,
                           "tolerance": float(solver_cfg["stop_tolerance"])},
        "solve_time_s": result.timings.get("total", 0.0),
        "time_per_iteration_ms": timing,
        "max_violation": violation, "limit_excess": excess,
        "max_dynamics_gap": result.max_gap,
        "actuated_joints": desc["robot"]["actuated_joints"],
        "robot": {"name": desc["robot"]["name"], "reduction": desc["robot"]["reduction"]},
        "experiment": desc["experiment"], "chapter": desc["chapter"], "solver": solver_cfg["name"],
        "dt": desc["dt"], "knots": N,
        "dual_infeasibility": getattr(result, "dual_infeasibility", float(np.sqrt(result.stop))),
        "touchdown": touchdown_report(robot, desc, xs),
        "final_state": final_state_report(robot, xs, wrenches),
        "history": result.history,
    }
    if desc.get("task", {}).get("kind") == "jump":
        meta["jump"] = jump_report(robot, desc, arrays, meta["touchdown"])
    physics = newton_euler_residual(robot, arrays)
    physics.pop("per_knot_relative", None)
    meta["physics_check"] = physics
    if hasattr(result, "qp_iterations"):
        meta["qp_iterations"] = result.qp_iterations
        meta["warm_start"] = result.warm_start
        meta["constraint_violation_per_kind"] = result.violation_per_kind
        if result.diagnostics:
            meta["diagnostics"] = result.diagnostics
    return arrays, meta


def run(problem_json, solver_cfg_path, out_npz, out_json, warm_start_cfg_path=None,
        warm_start_solution=None) -> dict:
    """Solve a problem description; mode ``constrained`` starts from the saved penalty
    solution ``warm_start_solution`` = (npz, json) of the same problem, or else from a new
    penalty solve with the settings ``warm_start_cfg_path`` (default
    ``configs/solvers/penalty.yaml``)."""
    desc = json.loads(Path(problem_json).read_text())
    solver_cfg = load_config(solver_cfg_path, "solver")
    penalty_cfg = load_config(warm_start_cfg_path or PENALTY_CONFIG, "solver")
    print(f"[solve] {desc['robot']['name']}/{desc['experiment']} mode {solver_cfg['name']}: "
          f"{len(desc['knots'])} knots", file=sys.stderr, flush=True)
    start = time.perf_counter()
    warm = None
    if solver_cfg["name"] == "constrained" and warm_start_solution:
        warm = load_warm_start(*warm_start_solution, desc)
    robot, problem, result = solve_description(desc, solver_cfg, penalty_cfg, warm)
    arrays, meta = results(desc, solver_cfg, robot, problem, result)
    used = [solver_cfg] + ([penalty_cfg] if solver_cfg["name"] == "constrained" else [])
    meta.update(provenance(desc["provenance"]["config_sha256"], *used))
    meta["problem_config_sha256"] = desc["provenance"]["config_sha256"]
    write_npz(out_npz, arrays)
    write_json(out_json, meta)
    print(f"[solve] status {meta['status']} after {meta['iterations']} iterations, cost "
          f"{meta['cost']:.6g}, gap {meta['max_dynamics_gap']:.1e}, "
          f"{time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
    return meta
