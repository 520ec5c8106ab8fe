"""Every result of a build as pandas tables.

    import wbto.results as R
    runs = R.runs("build/ci/work")                 # one row per solution
    ok = runs[(runs.status == "converged") & runs.task_achieved]
    first = ok.iloc[0]
    tr = R.trajectory("build/ci/work", first.robot, first.experiment, first.solver)
    tr[tr.filter(like="q.").columns[0]].plot()     # a joint angle over time (rad)

- :func:`runs`: one row per solution (``data/solutions/{robot}/{experiment}/{solver}.json``):
  robot, experiment, sweep point, solver, status, task, iterations, cost, the largest violation
  and limit excess per kind, provenance hashes.
- :func:`validations`: one row per MuJoCo validation (``data/validation/...``): controller,
  upright, fall time, joint RMSE, base drift, the largest survived push (``data/pushes/``).
- :func:`trajectory` / :func:`validation_trajectory`: one plan / one simulation as a tidy frame
  indexed by time ``t`` (s), one named column per joint and quantity; ``frame.attrs["units"]``
  maps every column to its unit. Impulse knots share the time of the next knot (``knot_kind``).

Everything is read from saved files (JSON and npz of the pipeline, docs/data-format.md); a file
that does not load or lacks a key raises :class:`ResultError` naming the file.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from .analysis.difficulty import survived_push

VIOLATION_KINDS = ("torque", "joint_position", "joint_velocity", "friction", "cop",
                   "cop_distance")
EXCESS_KINDS = ("torque", "joint_position", "joint_velocity")
SOLUTION_JSON_KEYS = ("status", "iterations", "cost", "robot", "experiment", "solver",
                      "actuated_joints", "knots", "dt")
SOLUTION_NPZ_KEYS = ("t", "xs", "us", "knot_kind", "com", "foot_left", "foot_right",
                     "wrench_left", "wrench_right", "cop_left", "cop_right",
                     "in_contact_left", "in_contact_right", "tau_limit", "v_limit", "q_lower",
                     "q_upper")
VALIDATION_JSON_KEYS = ("controller", "upright", "fallen_at_s", "joint_rmse",
                        "final_base_drift_m", "max_base_deviation", "actuated_joints", "sim_dt")
VALIDATION_NPZ_KEYS = ("t", "q_ref", "q_sim", "v_ref", "v_sim", "tau", "base_ref", "base_sim",
                       "base_deviation", "tilt_deg", "contact_force_left", "contact_force_right",
                       "in_plan")
SIDES = ("left", "right")
WRENCH = ("fx", "fy", "fz", "tx", "ty", "tz")
XYZ = ("x", "y", "z")


class ResultError(ValueError):
    """A result file that does not load, or lacks what its kind must hold."""


def _json(path: Path, keys=()) -> dict:
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultError(f"{path}: not a readable JSON file ({exc})") from exc
    missing = [k for k in keys if k not in data]
    if missing:
        raise ResultError(f"{path}: missing keys {missing}")
    return data


def _npz(path: Path, keys=()) -> dict:
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ResultError(f"{path}: not a readable npz file ({exc})") from exc
    missing = [k for k in keys if k not in data]
    if missing:
        raise ResultError(f"{path}: missing arrays {missing}")
    return data


def _solution_row(path: Path, root: Path) -> dict:
    meta = _json(path, SOLUTION_JSON_KEYS)
    sweep = meta.get("sweep") or {}
    row = {
        "robot": meta["robot"]["name"] if isinstance(meta["robot"], dict) else meta["robot"],
        "experiment": sweep.get("experiment", meta["experiment"]),
        "point": sweep.get("point"),
        "sweep_key": sweep.get("key"),
        "sweep_value": sweep.get("value"),
        "solver": meta["solver"],
        "status": meta["status"],
        "task_achieved": bool(meta.get("task_achieved", False)),
        "physics_check_passed": (meta.get("physics_check") or {}).get("passed"),
        "iterations": meta["iterations"],
        "solve_time_s": _solve_time(root, path),
        "cost": meta["cost"],
        "knots": meta["knots"],
        "dt": meta["dt"],
    }
    violation = meta.get("max_violation") or {}
    for kind in VIOLATION_KINDS:
        row[f"violation.{kind}"] = violation.get(kind)
    excess = meta.get("limit_excess") or {}
    for kind in EXCESS_KINDS:
        row[f"excess.{kind}"] = (excess.get(kind) or {}).get("max")
    row.update({"config_sha256": meta.get("config_sha256"),
                "problem_config_sha256": meta.get("problem_config_sha256"),
                "git_revision": meta.get("git_revision"),
                "file": str(path.relative_to(root))})
    return row


def _solve_time(root: Path, solution_json: Path):
    """The solve's wall time from its timing file (run times are not in the results)."""
    rel = solution_json.relative_to(root / "data" / "solutions")
    timing = root / "logs" / "timings" / "solve" / rel
    if not timing.is_file():
        return None
    return _json(timing).get("solve_time_s")


def runs(root=".") -> pd.DataFrame:
    """One row per solution below ``root/data/solutions`` (failed re-runs kept beside a valid
    solution, ``*.failed.json``, are left out), sorted by robot, experiment, point, solver.
    Columns: robot, experiment, point / sweep_key / sweep_value (sweep points; else None),
    solver, status, task_achieved, physics_check_passed, iterations, solve_time_s (from
    ``logs/timings``; None without it), cost, knots, dt, ``violation.<kind>`` (largest
    constraint violation: N m, rad, rad/s, N, N m, m), ``excess.<kind>`` (largest excess over
    the robot's limits), config_sha256, problem_config_sha256, git_revision, file."""
    root = Path(root)
    rows = [_solution_row(p, root)
            for p in sorted((root / "data" / "solutions").glob("*/*/*.json"))
            if not p.name.endswith(".failed.json")]
    frame = pd.DataFrame(rows)
    if frame.empty:
        return frame
    frame.attrs["units"] = {**{f"violation.{k}": u for k, u in zip(
        VIOLATION_KINDS, ("N m", "rad", "rad/s", "N", "N m", "m"))},
        **{f"excess.{k}": u for k, u in zip(EXCESS_KINDS, ("N m", "rad", "rad/s"))},
        "cost": "", "solve_time_s": "s", "dt": "s"}
    return frame.sort_values(["robot", "experiment", "point", "solver"], na_position="first",
                             kind="stable", ignore_index=True)


def validations(root=".") -> pd.DataFrame:
    """One row per MuJoCo validation below ``root/data/validation``: robot, experiment,
    solver, controller, upright, fallen_at_s, joint_rmse (rad, plan + hold), joint_rmse_plan,
    max_base_deviation_m, final_base_drift_m, final_tilt_deg, the largest survived push in the
    hold and in double support (fraction of the weight, from ``data/pushes``; None when not
    studied) and file."""
    root = Path(root)
    rows = []
    for path in sorted((root / "data" / "validation").glob("*/*/*/*.json")):
        meta = _json(path, VALIDATION_JSON_KEYS)
        robot, experiment, solver = path.parts[-4:-1]
        push_path = root / "data" / "pushes" / robot / experiment / solver / path.name
        study = _json(push_path) if push_path.is_file() else None
        rmse = meta["joint_rmse"]
        rows.append({
            "robot": robot, "experiment": experiment, "solver": solver,
            "controller": meta["controller"], "upright": bool(meta["upright"]),
            "fallen_at_s": meta["fallen_at_s"], "joint_rmse": rmse.get("overall"),
            "joint_rmse_plan": rmse.get("plan"),
            "max_base_deviation_m": meta["max_base_deviation"],
            "final_base_drift_m": meta["final_base_drift_m"],
            "final_tilt_deg": meta.get("final_tilt_deg"),
            "push_hold": survived_push(study, "hold")[0],
            "push_double_support": survived_push(study, "double_support")[0],
            "file": str(path.relative_to(root)),
        })
    return pd.DataFrame(rows)


def _columns(frame: dict, units: dict, name: str, values: np.ndarray, labels, unit: str):
    for j, label in enumerate(labels):
        column = f"{name}.{label}"
        frame[column] = values[:, j]
        units[column] = unit


def trajectory(root, robot: str, experiment: str, solver: str) -> pd.DataFrame:
    """The plan ``data/solutions/{robot}/{experiment}/{solver}`` as a frame indexed by ``t``
    (s, N+1 knots): ``knot``, ``knot_kind`` (the last state: ``terminal``); the base
    ``base.x|y|z`` (m), ``base.qx|qy|qz|qw``; per joint ``q.<joint>`` (rad), ``v.<joint>``
    (rad/s), ``tau.<joint>`` (N m; NaN at the last state) and its limits ``tau_limit.<joint>``,
    ``v_limit.<joint>``, ``q_lower.<joint>``, ``q_upper.<joint>``; per foot
    ``wrench_<side>.fx|fy|fz|tx|ty|tz`` (N, N m, sole frame; impulses N s at impulse knots),
    ``cop_<side>.x|y`` (m, NaN without contact), ``contact_<side>`` (bool) and
    ``foot_<side>.x|y|z`` (m); ``com.x|y|z`` (m). ``frame.attrs["units"]`` gives every unit."""
    root = Path(root)
    base = root / "data" / "solutions" / robot / experiment / solver
    meta = _json(base.with_suffix(".json"), SOLUTION_JSON_KEYS)
    arrays = _npz(base.with_suffix(".npz"), SOLUTION_NPZ_KEYS)
    joints = list(meta["actuated_joints"])
    nu = len(joints)
    xs, us, t = arrays["xs"], arrays["us"], arrays["t"]
    n = us.shape[0]
    if xs.shape[0] != n + 1 or t.shape[0] != n + 1 or us.shape[1] != nu:
        raise ResultError(f"{base}.npz: xs {xs.shape}, us {us.shape}, t {t.shape} do not match "
                          f"{nu} joints and N+1 knots (N = {n})")
    nq = xs.shape[1] - (nu + 6)
    if nq != nu + 7:
        raise ResultError(f"{base}.npz: state width {xs.shape[1]} is not 2 nu + 13 for "
                          f"{nu} joints")

    def pad(a):  # (N, ...) per interval -> (N+1, ...): NaN at the last state
        return np.concatenate([a.astype(float), np.full((1, *a.shape[1:]), np.nan)])

    frame, units = {"knot": np.arange(n + 1),
                    "knot_kind": np.append(arrays["knot_kind"].astype(str), "terminal")}, {}
    _columns(frame, units, "base", xs[:, :3], XYZ, "m")
    _columns(frame, units, "base", xs[:, 3:7], ("qx", "qy", "qz", "qw"), "")
    _columns(frame, units, "q", xs[:, 7:nq], joints, "rad")
    _columns(frame, units, "v", xs[:, nq + 6:], joints, "rad/s")
    _columns(frame, units, "tau", pad(us), joints, "N m")
    for key, unit in (("tau_limit", "N m"), ("v_limit", "rad/s"), ("q_lower", "rad"),
                      ("q_upper", "rad")):
        _columns(frame, units, key, np.tile(arrays[key], (n + 1, 1)), joints, unit)
    for side in SIDES:
        _columns(frame, units, f"wrench_{side}", pad(arrays[f"wrench_{side}"]), WRENCH,
                 "N|N m")
        _columns(frame, units, f"cop_{side}", pad(arrays[f"cop_{side}"]), ("x", "y"), "m")
        frame[f"contact_{side}"] = np.append(arrays[f"in_contact_{side}"].astype(bool), False)
        _columns(frame, units, f"foot_{side}", arrays[f"foot_{side}"], XYZ, "m")
    _columns(frame, units, "com", arrays["com"], XYZ, "m")
    out = pd.DataFrame(frame, index=pd.Index(t, name="t"))
    out.attrs["units"] = units
    out.attrs["source"] = str(base.with_suffix(".npz"))
    return out


def validation_trajectory(root, robot: str, experiment: str, solver: str,
                          controller: str) -> pd.DataFrame:
    """One MuJoCo validation as a frame indexed by ``t`` (s, 1 kHz, plan + hold): ``in_plan``;
    per joint ``q_ref.<joint>``, ``q_sim.<joint>`` (rad), ``v_ref``/``v_sim`` (rad/s), ``tau``
    (N m, applied); ``base_ref.x|y|z``, ``base_sim.x|y|z``, ``base_deviation.x|y|z`` (m);
    ``tilt_deg``; ``contact_force_<side>.x|y|z`` (N, world frame)."""
    root = Path(root)
    base = root / "data" / "validation" / robot / experiment / solver / controller
    meta = _json(base.with_suffix(".json"), VALIDATION_JSON_KEYS)
    arrays = _npz(base.with_suffix(".npz"), VALIDATION_NPZ_KEYS)
    joints = list(meta["actuated_joints"])
    m = arrays["t"].shape[0]
    for key in ("q_ref", "q_sim", "v_ref", "v_sim", "tau"):
        if arrays[key].shape != (m, len(joints)):
            raise ResultError(f"{base}.npz: '{key}' has shape {arrays[key].shape}, expected "
                              f"({m}, {len(joints)})")
    frame, units = {"in_plan": arrays["in_plan"].astype(bool)}, {}
    for key, unit in (("q_ref", "rad"), ("q_sim", "rad"), ("v_ref", "rad/s"),
                      ("v_sim", "rad/s"), ("tau", "N m")):
        _columns(frame, units, key, arrays[key], joints, unit)
    for key in ("base_ref", "base_sim", "base_deviation"):
        _columns(frame, units, key, arrays[key], XYZ, "m")
    frame["tilt_deg"] = arrays["tilt_deg"]
    units["tilt_deg"] = "deg"
    for side in SIDES:
        _columns(frame, units, f"contact_force_{side}", arrays[f"contact_force_{side}"], XYZ,
                 "N")
    out = pd.DataFrame(frame, index=pd.Index(arrays["t"], name="t"))
    out.attrs["units"] = units
    out.attrs["source"] = str(base.with_suffix(".npz"))
    return out


def export(root=".", out="exports", validation_runs: bool = False) -> dict:
    """Write the tables as CSV: ``out/runs.csv``, ``out/validations.csv``, every plan as
    ``out/trajectories/{robot}/{experiment}/{solver}.csv`` and, with ``validation_runs``, every
    simulation as ``out/validation/{robot}/{experiment}/{solver}/{controller}.csv`` (1 kHz: about
    100 times the rows of its plan). The units go to ``units.csv`` beside each table
    (column, unit). Returns {written file: rows}."""
    root, out = Path(root), Path(out)
    written = {}

    def write(frame: pd.DataFrame, path: Path, index: bool):
        path.parent.mkdir(parents=True, exist_ok=True)
        frame.to_csv(path, index=index, float_format="%.10g", lineterminator="\n")
        written[str(path)] = len(frame)
        units = frame.attrs.get("units")
        if units:
            pd.DataFrame(sorted(units.items()), columns=["column", "unit"]).to_csv(
                path.with_name(path.stem + ".units.csv"), index=False, lineterminator="\n")

    table = runs(root)
    write(table, out / "runs.csv", index=False)
    write(validations(root), out / "validations.csv", index=False)
    for row in table.itertuples():
        name = row.point or row.experiment
        write(trajectory(root, row.robot, name, row.solver),
              out / "trajectories" / row.robot / name / f"{row.solver}.csv", index=True)
    if validation_runs:
        for path in sorted((root / "data" / "validation").glob("*/*/*/*.json")):
            robot, experiment, solver = path.parts[-4:-1]
            write(validation_trajectory(root, robot, experiment, solver, path.stem),
                  out / "validation" / robot / experiment / solver / f"{path.stem}.csv",
                  index=True)
    return written
