"""Stage ``solve``: problem description -> solution npz + json (docs/data-format.md)."""
from __future__ import annotations

import copy
import functools
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..analysis.admissibility import contact_admissibility
from ..analysis.io import load_json, load_npz
from ..analysis.solution import (final_state_report, jump_report, kinematics, limit_excess,
                                 stability_violation, stage_wrenches, task_achievement,
                                 squat_report, walk_report,
                                 touchdown_report)
from ..config import load_config
from ..problems import build_problem, initial_guess
from ..problems.penalty_rows import al_penalty_rows
from ..provenance import provenance
from ..robots import load_robot
from ..native import BACKENDS, native_isa
from ..problems.native import native_problem, native_shooting_problem
from ..solvers import BoxFDDP, SolverSettings
from ..solvers.native_fddp import NativeBoxFDDP
from ..simulation.clearance import obstacle_clearance
from ..simulation.physics_check import newton_euler_residual
from ..solvers.constrained import ConstrainedSettings
from ..solvers.restart import combine_starts, solve_with_restart, verdict_of
from ..solvers.qp_backend import BUILD as QP_BUILD
from ..solvers.sqp import SQPSettings, WholeHorizonSQP
from .io import atomic_write, portable_path, write_json, write_npz, write_timing
from . import continuation
from .sequence import solve_sequence

MODES = ("penalty", "constrained")
#: the solvers of mode constrained: ``sqp`` (wbto.solvers.sqp, the default) and ``stagewise``
#: (wbto.solvers.constrained, kept while the SQP is measured against it)
ALGORITHMS = ("sqp", "stagewise")
PENALTY_CONFIG = Path(__file__).resolve().parents[3] / "configs" / "solvers" / "penalty.yaml"


def box_fddp(problem, settings: SolverSettings):
    """Box-FDDP of ``problem`` in the backend of ``settings``: ``native`` (the compiled core,
    the default) or ``python`` (the NumPy reference); both give the same iterates
    (tests/test_native_agreement.py)."""
    if settings.backend == "native":
        return NativeBoxFDDP(native_problem(problem), settings)
    if settings.backend == "python":
        return BoxFDDP(problem, settings)
    raise ValueError(f"backend: '{settings.backend}' is not available (allowed: {list(BACKENDS)})")


def penalty_solve(desc: dict, robot, problem, settings: SolverSettings, xs, us):
    """Box-FDDP of ``problem`` (the penalty problem of ``desc``) from (xs, us). With
    ``baumgarte.continuation`` in the description (position gains below ``alpha``, increasing)
    it first solves the problem at each of those gains, each from the plan of the one before,
    and then ``problem`` from the last plan: a high position gain from the initial guess
    diverges (docs/jumps.md). The result carries ``continuation`` (per gain: ``alpha``,
    ``status``, ``iterations``) and the time of those solves in ``timings['continuation']``;
    its ``iterations`` are those of the last solve."""
    steps, spent = [], 0.0
    for alpha in desc["baumgarte"].get("continuation", ()):
        stepped = dict(desc, baumgarte=dict(desc["baumgarte"], alpha=float(alpha)))
        step = box_fddp(build_problem(stepped, robot, roles=("cost", "penalty")),
                        settings).solve(xs, us)
        steps.append({"alpha": float(alpha), "status": step.status,
                      "iterations": int(step.iterations)})
        spent += float(step.timings.get("total", 0.0))
        print(f"[solve] Baumgarte continuation: alpha {alpha:g} {step.status} after "
              f"{step.iterations} iterations", file=sys.stderr, flush=True)
        if all(np.all(np.isfinite(x)) for x in step.xs):  # else the next from the same start
            xs, us = list(step.xs), list(step.us)
    result = box_fddp(problem, settings).solve(xs, us)
    if steps:
        result.continuation = steps
        result.timings = dict(result.timings, continuation=spent)
    return result


def solve_seconds(result) -> float:
    """The wall time of a solve, with that of its Baumgarte continuation (:func:`penalty_solve`)."""
    return float(result.timings.get("total", 0.0) + result.timings.get("continuation", 0.0))


def load_warm_start(npz_path, json_path, desc: dict) -> dict:
    """A saved penalty solution of the same problem as warm start: {xs, us, meta}."""
    meta = load_json(json_path)
    if meta.get("problem_config_sha256") != desc["provenance"]["config_sha256"]:
        raise ValueError(f"warm start {json_path} solves another problem (config hash "
                         f"{meta.get('problem_config_sha256')} != "
                         f"{desc['provenance']['config_sha256']}): rebuild it first")
    arrays = load_npz(npz_path)
    return {"xs": arrays["xs"], "us": arrays["us"], "meta": meta}


def load_experiment_start(npz_path, json_path, problem_json, desc: dict) -> dict:
    """The constrained plan of a sweep point's experiment itself (its own config: the point
    without the sweep's added limits, ``experiment_start`` in config.yaml ``sweeps``) as a
    warm start of the point: {xs, us, meta, from = the experiment}. ValueError when the plan is
    stale (not of ``problem_json``, :func:`load_warm_start`) or that problem has other knots or
    segments than ``desc``."""
    base = load_json(problem_json)
    warm = load_warm_start(npz_path, json_path, base)  # (its hash checked against base)

    def layout(d):
        return ([k["kind"] for k in d["knots"]],
                [(s["first_knot"], s["knots"]) for s in d.get("segments", [])])
    if base.get("experiment") != desc["experiment"] or base.get("sweep") or \
            layout(base) != layout(desc):
        raise ValueError(f"warm start {problem_json}: not the experiment "
                         f"{desc['experiment']} of this sweep point with the same knots and "
                         f"segments")
    return dict(warm, **{"from": desc["experiment"]})


COLD_LIMIT_WEIGHT = 1.0e6  # sweep_cold_limit_weight's default (solver.schema.json)


def cold_start(solver_cfg: dict) -> dict:
    """The marker of a sweep point's cold start (:func:`limits_penalised`): solved by
    :func:`solve_description` as its warm start, from no plan of another point."""
    return {"from": "cold", "limit_weight": float(solver_cfg.get("sweep_cold_limit_weight",
                                                                 COLD_LIMIT_WEIGHT))}


def limits_penalised(desc: dict, weight: float) -> dict:
    """A copy of a sweep point's description in which the penalty terms of its sweep's limits
    (``sweep.limits``: kinds ``joint_position``, ``joint_velocity``, ``apex``) that carry no
    weight of their own (0: mode penalty solves the experiment's own formulation,
    wbto.pipeline.sweep.point_config) get ``weight``. Its penalty plan is a plan near the
    point's limits from the initial guess alone: the cold start of the point's constrained
    solve (docs/sweeps.md "Two starts")."""
    kinds = set((desc.get("sweep") or {}).get("limits", []))
    out = copy.deepcopy(desc)
    entries = out["knots"] + [out["terminal"]] + [s["terminal"]
                                                  for s in out.get("segments", [])]
    for entry in entries:
        for term in entry.get("terms", []):
            if term.get("kind") in kinds and term.get("role") == "penalty" and \
                    float(term.get("weight", 0.0)) == 0.0:
                term["weight"] = float(weight)
    return out


def solve_sqp(problem, solver_cfg: dict, xs0, us0):
    """:class:`WholeHorizonSQP` of ``problem`` from (xs0, us0), one solve that owns its
    globalisation (merit line search, restoration) and its verdict. The knots and the QP are
    the compiled ones with ``backend: native`` (wbto.problems.native), the NumPy reference with
    ``backend: python``."""
    # its backend: that of the knots too; one line per iteration in the rule's log unless the
    # config says `verbose: false` (a long solve shows its progress)
    settings = SQPSettings.from_config(dict(solver_cfg, verbose=solver_cfg.get("verbose", True)))
    if settings.backend not in BACKENDS:
        raise ValueError(f"backend: '{settings.backend}' is not available (allowed: "
                         f"{list(BACKENDS)})")
    solved = native_shooting_problem(problem) if settings.backend == "native" else problem
    result = WholeHorizonSQP(solved, settings).solve(xs0, us0)
    result.attempts, result.al_phase = [], None
    return result


def solve_description(desc: dict, solver_cfg: dict, penalty_cfg: dict | None = None,
                      warm_start: dict | None = None):
    """(robot, problem, result) of a problem description in the mode ``solver_cfg['name']``.

    Mode ``penalty``: Box-FDDP with the penalised terms as costs. Mode ``constrained``: the
    penalised terms become hard constraints; with ``warm_start: penalty`` (default) the solve is
    warm-started by the penalty solution: the saved one (``warm_start``,
    :func:`load_warm_start`) or a new penalty solve (``penalty_cfg``, default
    ``configs/solvers/penalty.yaml``); its status and iterations are reported in
    ``result.warm_start``. With ``warm_start: none`` it starts cold from the initial guess
    (``initial_guess`` of ``penalty_cfg``) and ``warm_start`` (a saved solution) is ignored; the
    augmented-Lagrangian phase of :class:`ConstrainedFDDP` globalises it. ``warm_start`` =
    :func:`cold_start` (a marker, no plan): the penalty plan of :func:`limits_penalised` solved
    here from the initial guess.
    """
    mode = solver_cfg["name"]
    if mode not in MODES:
        raise ValueError(f"solver.name: '{mode}' is not available (allowed: {list(MODES)})")
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    saved = desc["robot"].get("q_nominal")
    if saved is not None and not np.array_equal(np.asarray(saved, float), robot.q_nominal):
        raise ValueError(f"robot.q_nominal of the problem description differs from the nominal "
                         f"posture that {desc['robot']['name']}'s config gives on this machine "
                         f"(largest difference "
                         f"{np.max(np.abs(np.asarray(saved, float) - robot.q_nominal)):.3g}); "
                         f"regenerate the problem (rule generate)")
    penalised = build_problem(desc, robot, roles=("cost", "penalty"))
    penalty_cfg = penalty_cfg or load_config(PENALTY_CONFIG, "solver")
    start = (solver_cfg if mode == "penalty" else penalty_cfg).get("initial_guess", "rollout")
    xs, us = initial_guess(desc, penalised, start)
    if mode == "penalty":
        settings = SolverSettings.from_config(solver_cfg)
        return robot, penalised, penalty_solve(desc, robot, penalised, settings, xs, us)
    problem = build_problem(desc, robot, roles=("cost",), constraint_roles=("penalty",))
    if solver_cfg.get("warm_start", "penalty") == "none":
        # cold start from the penalty config's initial guess; a saved penalty solution is not
        # used; the AL phase of ConstrainedFDDP globalises the solve (docs/solver.md)
        xs0, us0 = xs, us
        info = {"solver": "none", "initial_guess": start, "status": "none", "iterations": 0,
                "from_file": False}
    elif warm_start is not None and warm_start.get("from") != "cold":
        w = warm_start["meta"]
        xs0 = list(warm_start["xs"])
        us0 = [u if st.nu else np.zeros(0) for u, st in zip(warm_start["us"], problem.stages)]
        # from: "penalty" (this problem's saved penalty solution) or the sweep point whose
        # constrained plan was resampled onto these knots (wbto.pipeline.continuation)
        info = {"from": warm_start.get("from", "penalty"), "solver": w.get("solver", "penalty"),
                "status": w["status"], "iterations": w["iterations"],
                "from_file": True}  # its run time is in its own timing file
        if "skipped" in warm_start:  # continuation: the nearer points that were passed over
            info["skipped"] = warm_start["skipped"]
        if "screening" in warm_start:  # above a certified infeasible point: reduced budgets
            info["screening"] = warm_start["screening"]
    else:
        # a new penalty solve from the initial guess: of this problem's own formulation, or of
        # the cold start's (cold_start: the sweep's limits penalised, limits_penalised)
        start_desc, start_problem = desc, penalised
        head = {"from": "penalty", "solver": "penalty"}
        if warm_start is not None:
            weight = float(warm_start["limit_weight"])
            start_desc = limits_penalised(desc, weight)
            start_problem = build_problem(start_desc, robot, roles=("cost", "penalty"))
            head = {"from": "cold", "solver": "penalty", "limit_weight": weight}
        penalty_cfg = dict(penalty_cfg, verbose=solver_cfg.get("verbose", True))
        warm = penalty_solve(start_desc, robot, start_problem,
                             SolverSettings.from_config(penalty_cfg), xs, us)
        xs0, us0 = warm.xs, warm.us
        info = {**head, "status": warm.status, "iterations": warm.iterations,
                "solve_time_s": solve_seconds(warm),
                "from_file": False}
        if getattr(warm, "continuation", None):
            info["baumgarte_continuation"] = warm.continuation
    algorithm = solver_cfg.get("algorithm", "sqp")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm: '{algorithm}' is not available (allowed: "
                         f"{list(ALGORITHMS)})")
    if algorithm == "sqp":
        result = solve_sqp(problem, solver_cfg, xs0, us0)
        result.warm_start = info
        return robot, problem, result
    settings = ConstrainedSettings.from_config(solver_cfg)
    # cold start: the first AL subproblem is the penalty problem (rows without penalty weight
    # start at 1e-12); from a penalty solution those rows start at penalty_initial instead, so
    # that their penalty can grow within the AL phase's outer iterations (the touchdown
    # orientation of the walks: measured, docs/walks.md)
    floor = 1e-12 if info["solver"] == "none" else settings.al_penalty_initial
    result = solve_with_restart(problem, settings, al_penalty_rows(desc, problem, floor), xs0,
                                us0)
    if result.al_phase is not None:  # the AL phase's summary (its time is in solve_time_s)
        info["al_phase"] = {k: result.al_phase[k] for k in ("status", "outer",
                                                           "inner_iterations", "max_violation")}
    result.warm_start = info
    if result.attempts:  # the run times stay out of the solution JSON (split_timings)
        info["attempts"] = [{k: v for k, v in a.items() if k != "time_s"}
                            for a in result.attempts]
    return robot, problem, result


def results(desc, solver_cfg, robot, problem, result) -> tuple:
    """(arrays, metadata) of a solve."""
    nu, N = robot.nu, problem.horizon
    backend = solver_cfg.get("backend", SolverSettings.backend)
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
                               float(exp.get("min_normal_force", 0.0)), kinds,
                               exp.get("impulse_cop_fraction"))
    violation = {}
    for kind in sorted(applied):
        violation[kind] = stab[kind] if kind in stab else excess[kind]["max"]
    if "cop" in violation:
        violation["cop_distance"] = stab["cop_distance"]
    iters = max(result.iterations, 1)
    timing = {k: 1e3 * v / iters for k, v in result.timings.items()
              if k not in ("total", "continuation")}
    timing["total"] = 1e3 * result.timings.get("total", 0.0) / iters
    meta = {
        "status": result.status, "iterations": result.iterations, "cost": result.cost,
        "stop_criterion": {"text": result.message, "value": result.stop,
                           "tolerance": float(solver_cfg["stop_tolerance"])},
        "solve_time_s": solve_seconds(result),
        "time_per_iteration_ms": timing,
        "max_violation": violation, "limit_excess": excess,
        "max_dynamics_gap": result.max_gap,
        "actuated_joints": desc["robot"]["actuated_joints"],
        "robot": {"name": desc["robot"]["name"], "reduction": desc["robot"]["reduction"]},
        "experiment": desc["experiment"], "chapter": desc["chapter"], "solver": solver_cfg["name"],
        # the Box-FDDP backend (mode penalty, and the warm start of mode constrained)
        "backend": backend,
        # the build of the compiled dense kernels (bits differ between builds, not between runs)
        "native_isa": native_isa(backend),
        "dt": desc["dt"], "knots": N,
        "dual_infeasibility": getattr(result, "dual_infeasibility", float(np.sqrt(result.stop))),
        "touchdown": touchdown_report(robot, desc, xs),
        "final_state": final_state_report(robot, xs, wrenches),
        "history": result.history,
    }
    if desc.get("task", {}).get("kind") == "jump":
        meta["jump"] = jump_report(robot, desc, arrays, meta["touchdown"])
    if desc.get("task", {}).get("kind") == "walk":
        meta["walk"] = walk_report(robot, desc, arrays, meta["touchdown"])
    if desc.get("task", {}).get("kind") == "squat":
        meta["squat"] = squat_report(desc, arrays)
    if desc.get("sweep"):  # a sweep point (wbto.pipeline.sweep)
        meta["sweep"] = desc["sweep"]
    if getattr(result, "segments", None):  # a sequence (wbto.pipeline.sequence)
        meta["sequence"] = result.segments
    if getattr(result, "continuation", None):  # the gains solved first (penalty_solve)
        meta["baumgarte_continuation"] = result.continuation
    if desc.get("scene"):  # obstacles: the simulator and the checks put them in the scene
        meta["scene"] = desc["scene"]
        if desc["scene"].get("boxes"):  # feet and shanks against the boxes, from the plan
            meta["obstacle_clearance"] = obstacle_clearance(robot, arrays["xs"],
                                                            desc["scene"]["boxes"],
                                                            t=arrays["t"])
    physics = newton_euler_residual(robot, arrays)
    physics.pop("per_knot_relative", None)
    meta["physics_check"] = physics
    # can flat rigid soles execute it? (not part of task_achieved: docs/data-format.md)
    meta["executability"] = contact_admissibility(robot, arrays)
    # executable (wbto's default) or thesis (the thesis's formulation, kept as a variant)
    meta["formulation"] = desc["experiment_config"].get("formulation", "executable")
    if hasattr(result, "qp_iterations"):
        meta["qp_iterations"] = result.qp_iterations
        meta["qp_backend"] = QP_BUILD
        meta["warm_start"] = result.warm_start
        meta["constraint_violation_per_kind"] = result.violation_per_kind
    if getattr(result, "feasibility", None):  # minimum-violation solve (run times excluded)
        meta["feasibility"] = {k: v for k, v in result.feasibility.items() if k != "time_s"}
    if result.diagnostics:
        meta["diagnostics"] = result.diagnostics
    meta["task_achieved"], meta["task_errors"] = task_achievement(desc, meta, arrays)
    return arrays, meta


def fallback_results(desc, solver_cfg, problem, result, error) -> tuple:
    """(arrays, metadata) when the analysis of a failed solve raises (e.g. on a non-finite
    trajectory): the solver's outcome, the states and torques, and the error."""
    us = [u if len(u) else np.zeros(len(desc["torque_bounds"]["lower"])) for u in result.us]
    arrays = {"t": np.concatenate([[0.0], np.cumsum([s.dt for s in problem.stages])]),
              "xs": np.array(result.xs, float), "us": np.array(us, float),
              "knot_kind": np.array([s.kind for s in problem.stages])}
    meta = {"status": result.status, "iterations": result.iterations, "cost": result.cost,
            "stop_criterion": {"text": result.message, "value": result.stop,
                               "tolerance": float(solver_cfg["stop_tolerance"])},
            "solve_time_s": result.timings.get("total", 0.0),
            "max_dynamics_gap": result.max_gap,
            "actuated_joints": desc["robot"]["actuated_joints"],
            "robot": {"name": desc["robot"]["name"], "reduction": desc["robot"]["reduction"]},
            "experiment": desc["experiment"], "chapter": desc["chapter"],
            "solver": solver_cfg["name"], "dt": desc["dt"], "knots": problem.horizon,
            "history": result.history, "diagnostics": dict(result.diagnostics),
            "analysis_error": f"{type(error).__name__}: {error}"}
    if desc.get("sweep"):
        meta["sweep"] = desc["sweep"]
    if getattr(result, "segments", None):
        meta["sequence"] = result.segments
    if desc.get("scene"):
        meta["scene"] = desc["scene"]
    if getattr(result, "warm_start", None):
        meta["warm_start"] = result.warm_start
    if getattr(result, "feasibility", None):
        meta["feasibility"] = {k: v for k, v in result.feasibility.items() if k != "time_s"}
    meta["task_achieved"], meta["task_errors"] = task_achievement(desc, meta)
    return arrays, meta


def finite_json(obj, path="") -> tuple:
    """(copy of ``obj`` with every non-finite float replaced by ``None``, the JSON paths of
    those floats, e.g. ``cost`` or ``history[3].stop``): the solution JSON stays strict JSON."""
    bad = []

    def walk(o, p):
        if isinstance(o, dict):
            return {k: walk(v, f"{p}.{k}" if p else str(k)) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [walk(v, f"{p}[{i}]") for i, v in enumerate(o)]
        if isinstance(o, np.ndarray):
            return walk(o.tolist(), p)
        if isinstance(o, (np.bool_,)):
            return bool(o)
        if isinstance(o, (np.integer,)):
            return int(o)
        if isinstance(o, (float, np.floating)):
            if not math.isfinite(float(o)):
                bad.append(p)
                return None
            return float(o)
        return o

    return walk(obj, path), bad


def _converged_same(json_path, npz_path, meta) -> bool:
    """Does ``json_path`` (with ``npz_path``) hold a converged solution of the same problem
    with the same solver settings (``problem_config_sha256``, ``config_sha256``)?"""
    try:
        old = json.loads(Path(json_path).read_text())
    except (OSError, ValueError):
        return False
    return (Path(npz_path).exists() and old.get("status") == "converged"
            and old.get("problem_config_sha256") == meta["problem_config_sha256"]
            and old.get("config_sha256") == meta["config_sha256"])


def output_paths(out_npz, out_json) -> dict:
    """Where a solve writes: the outputs, ``{solver}.failed.npz/.json`` next to them (a result
    that did not converge while a valid one of the same problem exists), and the copy of the
    last converged outputs in ``.valid/`` (Snakemake deletes a rule's outputs before running
    it, so this copy is what a failed re-run restores)."""
    out_npz, out_json = Path(out_npz), Path(out_json)
    keep = out_json.parent / ".valid"
    return {"npz": out_npz, "json": out_json,
            "failed_npz": out_npz.with_name(f"{out_npz.stem}.failed.npz"),
            "failed_json": out_json.with_name(f"{out_json.stem}.failed.json"),
            "valid_npz": keep / out_npz.name, "valid_json": keep / out_json.name}


def write_solution(out_npz, out_json, arrays, meta) -> str:
    """Write a solve's outputs without overwriting a valid solution (docs/data-format.md).

    A converged result (or one with no valid predecessor) goes to the outputs; a converged one
    is also copied to ``.valid/`` and removes a stale ``.failed`` pair. A result that did not
    converge while the outputs, or their copy in ``.valid/``, hold a converged solution of the
    same problem and solver settings goes to ``{solver}.failed.npz/.json``; the valid one stays
    (restored from ``.valid/`` when Snakemake has deleted the outputs). Returns ``outputs``,
    ``failed`` (outputs kept) or ``failed, restored`` (outputs restored from ``.valid/``)."""
    p = output_paths(out_npz, out_json)
    meta, bad = finite_json(meta)
    meta["nonfinite_fields"] = list(meta.get("nonfinite_fields") or []) + bad
    if meta["status"] != "converged":
        for src in ("", "valid_"):
            if _converged_same(p[f"{src}json"], p[f"{src}npz"], meta):
                meta["valid_solution_kept"] = str(p["json"])
                write_npz(p["failed_npz"], arrays)
                write_json(p["failed_json"], meta)
                if src:
                    for ext in ("npz", "json"):
                        atomic_write(p[ext], lambda f, s=p[f"valid_{ext}"]: f.write(
                            Path(s).read_bytes()))
                    return "failed, restored"
                return "failed"
    write_npz(p["npz"], arrays)
    write_json(p["json"], meta)
    if meta["status"] == "converged":
        p["valid_json"].parent.mkdir(parents=True, exist_ok=True)
        for ext in ("npz", "json"):
            atomic_write(p[f"valid_{ext}"], lambda f, s=p[ext]: f.write(Path(s).read_bytes()))
            p[f"failed_{ext}"].unlink(missing_ok=True)
    return "outputs"


TIMING_KEYS = ("solve_time_s", "time_per_iteration_ms")


def split_timings(meta: dict) -> tuple:
    """(metadata without run times, the run times): wall-clock times differ on every run, so
    they go to their own timing file and the solution JSON is identical on every rebuild."""
    meta = dict(meta)
    timings = {key: meta.pop(key) for key in TIMING_KEYS if key in meta}
    if isinstance(meta.get("warm_start"), dict) and "solve_time_s" in meta["warm_start"]:
        meta["warm_start"] = dict(meta["warm_start"])
        timings["warm_start_solve_time_s"] = meta["warm_start"].pop("solve_time_s")
    return meta, timings


def resampled_start(candidate: dict, desc: dict) -> dict:
    """The plan of another sweep point (a candidate of :func:`continuation.load_neighbours`)
    resampled onto the knots of ``desc`` (:func:`continuation.continuation_warm_start`)."""
    model = load_robot(desc["robot"]["config"], desc["robot"]["reduction"]).model
    return continuation.continuation_warm_start(candidate, desc, model)


def choose_warm_start(desc: dict, warm_start_solution=None, neighbours=None) -> dict | None:
    """The warm start of a mode-constrained solve: for a sweep point with ``neighbours`` =
    ``[(npz, json, problem json)]`` (the constrained solutions of the smaller points of its
    sweep, nearest first), the nearest one within limits resampled onto this problem's knots
    (:mod:`wbto.pipeline.continuation`; ``from`` = its point name); else the saved penalty
    solution ``warm_start_solution`` = (npz, json) of the same problem (``from`` = penalty;
    hash-checked by :func:`load_warm_start`); else None (a new penalty solve). ``skipped``:
    the neighbours passed over (not within limits)."""
    skipped = []
    if neighbours and desc.get("sweep") and not desc.get("segments"):
        chosen, skipped = continuation.select_warm_start(
            continuation.load_neighbours(neighbours), desc)
        if chosen is not None:
            warm = resampled_start(chosen, desc)
            warm["skipped"] = skipped
            print(f"[solve] warm start: the constrained plan of {chosen['point']} resampled "
                  f"onto {len(desc['knots'])} knots", file=sys.stderr, flush=True)
            return warm
    if not warm_start_solution:
        return None
    warm = load_warm_start(*warm_start_solution, desc)
    warm["from"] = "penalty"
    if neighbours:
        warm["skipped"] = skipped
        print(f"[solve] warm start: this problem's penalty plan (no smaller point within limits"
              f"{': ' + ', '.join(s['point'] for s in skipped) if skipped else ''})",
              file=sys.stderr, flush=True)
    return warm


NO_START = object()  # second_start: there is no other start


def start_name(warm) -> str:
    """The name of a warm start in the verdict's evidence: the point whose plan it is, or
    ``penalty`` (this problem's penalty plan, saved or solved here)."""
    return (warm or {}).get("from") or "penalty"


def second_start_applies(desc: dict, solver_cfg: dict, result) -> bool:
    """Whether a sweep point is solved from a second start (``sweep_starts: 2``, the SQP): its
    first start did not find a plan within every row, so its verdict would rest on one start's
    local evidence."""
    return (solver_cfg.get("name") == "constrained" and bool(desc.get("sweep"))
            and int(solver_cfg.get("sweep_starts", 1)) >= 2
            and solver_cfg.get("algorithm") == "sqp" and verdict_of(result) != "feasible")


def second_start(desc: dict, warm, warm_start_solution=None, neighbours=None,
                 solver_cfg: dict | None = None):
    """The other start of a sweep point (:func:`second_start_applies`): after the plan of a
    smaller point (continuation), this problem's penalty plan (the saved one, else None: solved
    by :func:`solve_description`); after the penalty plan, the plan of the nearest smaller
    point of the sweep (else its origin) whatever its verdict (e.g. the certified
    minimum-violation plan of an
    infeasible point), resampled; :data:`NO_START` when there is none. With
    ``sweep_second_start: cold`` (``solver_cfg``) the other start of a continuation start is
    the :func:`cold_start` instead of the penalty plan."""
    if start_name(warm) not in ("penalty", "cold"):  # after a continuation start
        if (solver_cfg or {}).get("sweep_second_start", "penalty") == "cold":
            return cold_start(solver_cfg)
        if warm_start_solution:
            return dict(load_warm_start(*warm_start_solution, desc), **{"from": "penalty"})
        return None
    for c in continuation.load_neighbours(neighbours or []):
        if continuation.continues(c["meta"], desc) and c["meta"].get("solver") == \
                "constrained":
            return resampled_start(c, desc)
    return NO_START


def first_start_budget(desc: dict, solver_cfg: dict) -> int:
    """The iteration budget of a sweep point's first start when it has a second one
    (``sweep_first_iterations``, below ``max_iterations``; 0: none, the first start gets them
    all). A start that creeps in restoration spends the whole budget undecided while the other
    start decides the point (measured: docs/sweeps.md); it is continued only when the other does
    not decide either."""
    budget = int(solver_cfg.get("sweep_first_iterations", 0))
    full = int(solver_cfg.get("max_iterations", 100))
    if not budget or budget >= full or not desc.get("sweep") or \
            int(solver_cfg.get("sweep_starts", 1)) < 2 or solver_cfg.get("algorithm") != "sqp":
        return 0
    return budget


def continued_start(result, name: str) -> dict:
    """A warm start (as :func:`load_warm_start`) at the end point of ``result``, a solve of the
    same problem stopped by its iteration budget."""
    return {"xs": result.xs, "us": result.us, "from": name,
            "meta": {"solver": "constrained", "status": result.status,
                     "iterations": result.iterations}}


def solve_from_starts(desc: dict, solver_cfg: dict, penalty_cfg: dict, warm, other=None):
    """(robot, problem, result) of a sweep point or any other problem from ``warm`` and, where
    :func:`second_start_applies`, from the second start that ``other()`` returns (None: no
    second start; ``other()`` is :data:`NO_START` when there is none). With a
    :func:`first_start_budget` the first start stops there; when neither start decides, it goes
    on from its end point with the rest of ``max_iterations``; after a first start certified
    infeasible the second one gets that budget too (it checks the certificate). One result, the
    starts combined (:func:`combine_starts`)."""
    name = (desc.get("sweep") or {}).get("point", desc["experiment"])
    cap = first_start_budget(desc, solver_cfg)
    # nothing comes after the first start: the whole budget
    budget = cap if other is not None and cap and other() is not NO_START else 0
    first_cfg = dict(solver_cfg, max_iterations=budget) if budget else solver_cfg
    robot, problem, result = solve_description(desc, first_cfg, penalty_cfg, warm)
    if other is None or not second_start_applies(desc, solver_cfg, result) or \
            other() is NO_START:
        return robot, problem, result
    first_name, then = start_name(warm), other()
    print(f"[solve] {name}: {verdict_of(result)} from {first_name}; a second start: "
          f"{start_name(then)}", file=sys.stderr, flush=True)
    # after a certificate the second start only checks it: the same capped budget (an
    # undecided check leaves the verdict as it is; measured, docs/sweeps.md: two forward points
    # certified from the chain, then 100 undecided iterations each from the penalty plan)
    check = cap if verdict_of(result) == "infeasible" else 0
    second_cfg = dict(solver_cfg, max_iterations=check) if check else solver_cfg
    _, _, again = solve_description(desc, second_cfg, penalty_cfg, then)
    solves = [(first_name, result), (start_name(then), again)]
    rest = int(solver_cfg.get("max_iterations", 100)) - result.iterations
    if budget and result.status == "max_iterations" and rest > 0 and \
            verdict_of(again) == "undecided":
        # neither start decided: the first one goes on from where its budget stopped it
        print(f"[solve] {name}: undecided from both starts; {first_name} continued for "
              f"{rest} iterations", file=sys.stderr, flush=True)
        more_name = f"{first_name}, continued"
        _, _, more = solve_description(desc, dict(solver_cfg, max_iterations=rest),
                                       penalty_cfg, continued_start(result, more_name))
        solves.append((more_name, more))
    result = combine_starts(solves)
    result.warm_start = dict(result.warm_start, starts=result.starts)
    return robot, problem, result


def solve_segment(desc: dict, solver_cfg: dict, penalty_cfg: dict, warm, other=None):
    """One segment of a sequence (:func:`wbto.pipeline.sequence.solve_sequence`) from ``warm``
    and, as a sweep point's second start (:func:`solve_from_starts`), from ``other`` (its slice
    of another plan of the sequence; None: a new penalty solve, as in
    :func:`solve_description`)."""
    return solve_from_starts(desc, solver_cfg, penalty_cfg, warm,
                             lambda: other)


def for_description(solver_cfg: dict, desc: dict) -> dict:
    """``solver_cfg`` as it applies to ``desc``: a sweep point (its ``sweep`` block; the limit
    study's grid and bisection points) in mode constrained is solved with ``sweep_algorithm``
    when the config names one, every other problem with ``algorithm``; with ``sweep_stop:
    feasible`` the SQP stops there at its first gap-free iterate within every row
    (``sqp.stop_when_feasible``: the point's question is whether its rows can be met)."""
    if solver_cfg.get("name") == "constrained" and desc.get("sweep"):
        out = dict(solver_cfg)
        if "sweep_algorithm" in solver_cfg:
            out["algorithm"] = solver_cfg["sweep_algorithm"]
        if solver_cfg.get("sweep_stop", "kkt") == "feasible":
            out["sqp"] = dict(solver_cfg.get("sqp") or {}, stop_when_feasible=True)
        return out
    return solver_cfg


def screened(solver_cfg: dict, after: str) -> tuple:
    """(settings, record) of a sweep point above the certified infeasible point ``after`` with
    no plan within limits between them: ``solver_cfg`` with its ``screening`` budgets
    (stagewise ``max_iterations``, the AL phase's ``max_inner_total``, the minimum-violation
    solve's ``max_iterations``). Beyond the feasibility boundary these points would otherwise
    spend the full budgets (measured, docs/sweeps.md "Screening"); their verdicts keep their
    meaning (``infeasible`` only with the certificate, else ``undecided``)."""
    budget = solver_cfg.get("screening")
    if not budget or solver_cfg.get("algorithm", "sqp") != "stagewise":
        # the SQP decides such a point by its own restoration (its certificate)
        return solver_cfg, None
    cfg = dict(solver_cfg, max_iterations=int(budget["max_iterations"]))
    glob = cfg.get("globalisation", {})
    if isinstance(glob, str):
        glob = {"method": glob}
    cfg["globalisation"] = dict(glob, max_inner_total=int(budget["max_inner_total"]))
    cfg["infeasibility"] = dict(cfg.get("infeasibility", {}),
                                max_iterations=int(budget["infeasibility_max_iterations"]))
    return cfg, {"after": after, **{k: int(v) for k, v in sorted(budget.items())}}


def run(problem_json, solver_cfg_path, out_npz, out_json, warm_start_cfg_path=None,
        warm_start_solution=None, timing_json=None, warm_start_neighbours=None,
        warm_start_plan=None, warm_start_experiment=None) -> dict:
    """Solve a problem description; mode ``constrained`` starts from the saved penalty
    solution ``warm_start_solution`` = (npz, json) of the same problem, or else from a new
    penalty solve with the settings ``warm_start_cfg_path`` (default
    ``configs/solvers/penalty.yaml``); a sweep point with ``warm_start_neighbours`` (the
    constrained solutions of the smaller points, :func:`choose_warm_start`) from the nearest
    one within limits; with ``warm_start_plan`` = (npz, json, problem json) from that plan of
    another point of the sweep, whatever its value (the boundary's recheck from above,
    :func:`wbto.pipeline.boundary.recheck_below`). A sequence point with
    ``warm_start_experiment`` = (npz, json, problem json), the constrained plan of its
    experiment without the sweep's added limits (:func:`load_experiment_start`), starts each
    segment from that plan first and from its penalty plan second. Run times go to
    ``timing_json`` (when given), not into the solution JSON. Returns the metadata with the run
    times."""
    desc = load_json(problem_json)
    solver_cfg = load_config(solver_cfg_path, "solver")
    penalty_cfg = load_config(warm_start_cfg_path or PENALTY_CONFIG, "solver")
    name = (desc.get("sweep") or {}).get("point", desc["experiment"])  # a sweep point's name
    print(f"[solve] {desc['robot']['name']}/{name} mode {solver_cfg['name']}: "
          f"{len(desc['knots'])} knots", file=sys.stderr, flush=True)
    start = time.perf_counter()
    solver_cfg = for_description(solver_cfg, desc)
    warm = None
    if solver_cfg["name"] == "constrained" and warm_start_plan is not None:
        chosen = continuation.load_neighbours([warm_start_plan])[0]
        if not continuation.continues(chosen["meta"], desc):
            raise ValueError(f"warm start {chosen['point']}: not a point of the sweep of "
                             f"{name}")
        warm = resampled_start(chosen, desc)
        print(f"[solve] warm start: the constrained plan of {chosen['point']} resampled onto "
              f"{len(desc['knots'])} knots", file=sys.stderr, flush=True)
    elif solver_cfg["name"] == "constrained" and desc.get("sweep") and \
            solver_cfg.get("warm_start") == "cold":
        warm = cold_start(solver_cfg)  # a sweep point from no plan (limits_penalised)
        print(f"[solve] warm start: cold, a penalty solve with the sweep's limits penalised "
              f"({warm['limit_weight']:g})", file=sys.stderr, flush=True)
    elif solver_cfg["name"] == "constrained" and \
            solver_cfg.get("warm_start", "penalty") in ("penalty", "cold"):
        warm = choose_warm_start(desc, warm_start_solution, warm_start_neighbours)
        after = continuation.screened_by((warm or {}).get("skipped", []))
        record = None
        if after:
            solver_cfg, record = screened(solver_cfg, after)
        if record:
            warm["screening"] = record
            print(f"[solve] screening: {after} is certified infeasible and no point between is "
                  f"within limits: budgets {record}", file=sys.stderr, flush=True)
    if desc.get("segments") and solver_cfg["name"] == "constrained" and \
            warm_start_experiment is not None and desc.get("sweep"):
        # a sequence point (jump_obstacles): each segment from the plan without the sweep's
        # limits, then from its penalty plan (measured, docs/sweeps.md "The obstacle sequence")
        first = load_experiment_start(*warm_start_experiment, desc)
        print(f"[solve] warm start: the constrained plan of {desc['experiment']} (without the "
              f"sweep's limits); second start: this problem's penalty plan", file=sys.stderr,
              flush=True)
        robot, problem, result = solve_sequence(desc, solve_segment, solver_cfg, penalty_cfg,
                                                first, warm)
    elif desc.get("segments"):  # a sequence of problems (jump_obstacles), solved in order
        robot, problem, result = solve_sequence(desc, solve_description, solver_cfg,
                                                penalty_cfg, warm)
    else:
        # (a recheck from above is itself the other start of a grid point)
        other = None if warm_start_plan is not None else functools.cache(
            lambda: second_start(desc, warm, warm_start_solution, warm_start_neighbours,
                                 solver_cfg))
        robot, problem, result = solve_from_starts(desc, solver_cfg, penalty_cfg, warm, other)
    try:
        with np.errstate(all="ignore"):
            arrays, meta = results(desc, solver_cfg, robot, problem, result)
    except Exception as err:  # only a failed solve may break the analysis
        if result.status == "converged":
            raise
        arrays, meta = fallback_results(desc, solver_cfg, problem, result, err)
    used = [solver_cfg] + ([penalty_cfg] if solver_cfg["name"] == "constrained" else [])
    meta.update(provenance(desc["provenance"]["config_sha256"], *used))
    meta["problem_config_sha256"] = desc["provenance"]["config_sha256"]
    raw = meta
    meta, bad = finite_json(raw)
    meta["nonfinite_fields"] = bad
    meta, timings = split_timings(meta)
    where = write_solution(out_npz, out_json, arrays, meta)
    write_timing(timing_json, {"output": portable_path(out_json), **timings})
    meta = {**meta, **{k: v for k, v in timings.items() if k in TIMING_KEYS}}
    cost, gap = float(raw["cost"]), float(raw["max_dynamics_gap"])
    print(f"[solve] status {meta['status']} after {meta['iterations']} iterations, cost "
          f"{cost:.6g}, gap {gap:.1e}, task achieved {meta['task_achieved']}, "
          f"{time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
    if meta.get("diagnostics"):
        print(f"[solve] diagnostics: {meta['diagnostics']}", file=sys.stderr, flush=True)
    if where != "outputs":
        p = output_paths(out_npz, out_json)
        print(f"[solve] not converged: written to {p['failed_json']} (+ npz); the converged "
              f"solution of the same problem in {p['json']} is kept"
              + (" (restored from .valid/)" if "restored" in where else ""),
              file=sys.stderr, flush=True)
    return meta
