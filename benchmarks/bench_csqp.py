"""wbto mode ``constrained`` against mim-solvers' CSQP on the same problem rebuilt in Crocoddyl.

Usage (from the repository root, with the project's venv; the peer venv first, once)::

    bash benchmarks/peers/setup.sh
    .venv/bin/python benchmarks/bench_csqp.py [--repeats 3] [--max-run-seconds 300] \
        [--out benchmarks/csqp.csv] [--problems talos/jump_forward ...]

Problems: the Talos forward and vertical jumps, and RH5's when ``WBTO_RH5_DIR`` is set. Their
descriptions are written once by wbto's ``describe`` (this venv, pin 4.1.0) to
``benchmarks/results/csqp/`` and both sides read the same JSON. Solvers, each run a fresh
process with ``OMP/OPENBLAS/MKL_NUM_THREADS=1``, interleaved per repeat (a, b, c, a, b, c, ...):

- ``csqp`` / ``cold``: mim-solvers' CSQP on croc_problem's ``constrained`` build
  (``benchmarks/peers/solve_csqp.py`` in ``benchmarks/peers/.venv``), from wbto's initial
  guess of the penalty config (``initial_guess`` of ``configs/solvers/penalty.yaml``, e.g.
  ``ballistic``), computed by wbto's ``initial_guess`` and handed over as an npz
  (``--init-npz``), so that both sides start from the same trajectory (column
  ``initial_guess``);
- ``wbto`` / ``cold``: ``solve_description`` with ``configs/solvers/constrained.yaml`` and
  ``warm_start: none`` (same initial guess, AL phase then stagewise QPs);
- ``wbto`` / ``warm``: the same with ``warm_start: penalty`` (the default: a Box-FDDP penalty
  solve first; its time is in ``warm_start_time_s``, not in ``solve_time_s``).

A run longer than ``--max-run-seconds`` is killed and recorded with status ``timeout``. Every
returned trajectory (CSQP's too) is evaluated by wbto's own measures on wbto's constrained
problem: ``cost`` (the sum of the stage and terminal costs), ``max_violation`` (largest distance
of a constraint row outside its set, as ``ConstrainedFDDP._violation``), ``torque_excess``
(largest excess over the torque box), ``max_gap`` (largest ``|f(x_k, u_k) ⊖ x_{k+1}|`` and
``|x_0 ⊖ x̄_0|``). Output: ``--out`` (CSV, one row per run), ``<out>.machine.json`` and a
Markdown table of medians on stdout (``--summary-only`` prints it again from the CSV).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from machine_info import cpu_model, package_versions

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT / "benchmarks" / "peers"
PEER_PYTHON = PEERS / ".venv" / "bin" / "python"
WORK = ROOT / "benchmarks" / "results" / "csqp"
CONSTRAINED_CFG = ROOT / "configs" / "solvers" / "constrained.yaml"
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
PENALTY_CFG = ROOT / "configs" / "solvers" / "penalty.yaml"
RUNS = (("csqp", "cold"), ("wbto", "cold"), ("wbto", "warm"))
FIELDS = ["robot", "experiment", "knots", "solver", "start", "initial_guess", "repeat", "status",
          "iterations",
          "al_inner_iterations", "solve_time_s", "primal_tolerance_iteration",
          "primal_tolerance_time_s", "warm_start_time_s", "warm_start_iterations", "wall_time_s",
          "cpu_time_s", "cost", "max_violation", "torque_excess", "max_gap",
          "solver_reported_cost", "solver_reported_violation", "kkt", "qp_iterations",
          "peak_rss_mb", "loadavg_1min", "message"]


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def problems(with_rh5: bool) -> list:
    out = [("talos", "jump_forward"), ("talos", "jump_vertical")]
    if with_rh5:
        out += [("rh5", "jump_forward"), ("rh5", "jump_vertical")]
    return out


def description_path(robot: str, experiment: str) -> Path:
    return WORK / f"{robot}_{experiment}.json"


def write_description(robot: str, experiment: str) -> Path:
    from wbto.config import load_config
    from wbto.pipeline.generate import describe
    from wbto.provenance import provenance
    rc = load_config(ROOT / "configs" / "robots" / f"{robot}.yaml", "robot")
    ec = load_config(ROOT / "configs" / "experiments" / f"{experiment}.yaml", "experiment")
    desc = describe(rc, ec)
    desc["provenance"] = provenance(rc, ec)
    path = description_path(robot, experiment)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(desc))
    return path


# ----- workers -----------------------------------------------------------------------------------
def wbto_worker(desc_path: str, start: str, out_npz: str) -> dict:
    """One wbto constrained solve (``start`` cold | warm) in this fresh process."""
    from wbto.config import load_config
    from wbto.pipeline.solve import solve_description
    desc = json.loads(Path(desc_path).read_text())
    cfg_path = os.environ.get("WBTO_BENCH_CONSTRAINED_CFG", str(CONSTRAINED_CFG))
    cfg = dict(load_config(cfg_path, "solver"), verbose=False,
               warm_start="none" if start == "cold" else "penalty")
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    robot, problem, result = solve_description(desc, cfg)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    us = [u if len(u) else np.zeros(robot.nu) for u in result.us]
    np.savez(out_npz, xs=np.array(result.xs, float), us=np.array(us, float))
    warm = result.warm_start or {}
    return {"status": result.status, "iterations": result.iterations,
            "solve_time_s": result.timings["total"],
            "warm_start_time_s": warm.get("solve_time_s", ""),
            "warm_start_iterations": warm.get("iterations", "") if start == "warm" else "",
            "cpu_time_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
            "wall_time_s": wall, "cost": float(result.cost),
            "max_violation": float(getattr(result, "max_violation", float("nan"))),
            "qp_iterations": getattr(result, "qp_iterations", ""),
            "peak_rss_mb": _rss_mb(), "message": result.message,
            "al_phase": warm.get("al_phase")}


def load_config_guess() -> str:
    """The penalty config's ``initial_guess``: wbto's and CSQP's cold start."""
    from wbto.config import load_config
    return load_config(PENALTY_CFG, "solver").get("initial_guess", "rollout")


def write_guess(desc_path: Path, kind: str | None = None) -> tuple[Path, str]:
    """(npz, kind): the initial guess ``kind`` of the description (default: wbto's cold-start
    guess, the ``initial_guess`` of the penalty config, as ``solve_description`` computes it),
    written beside the description as ``xs`` (N+1, nx), ``us`` (N, nu; zeros at the impact
    knot) for a peer solver's ``--init-npz``."""
    from wbto.problems import build_problem, initial_guess
    from wbto.robots import load_robot
    kind = kind or load_config_guess()
    desc = json.loads(desc_path.read_text())
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    xs, us = initial_guess(desc, build_problem(desc, robot, roles=("cost", "penalty")), kind)
    path = desc_path.with_suffix(f".guess_{kind}.npz")
    np.savez(path, xs=np.array(xs, float),
             us=np.array([u if len(u) else np.zeros(robot.nu) for u in us], float))
    return path, kind


# ----- wbto's measures of a trajectory ------------------------------------------------------------
_PROBLEMS = {}


def evaluate(desc_path: Path, npz: Path) -> dict:
    """wbto's cost, max violation, torque excess and max gap of the trajectory in ``npz`` on
    wbto's constrained problem of the description."""
    from wbto.problems import build_problem
    from wbto.robots import load_robot
    key = str(desc_path)
    if key not in _PROBLEMS:
        desc = json.loads(desc_path.read_text())
        robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
        _PROBLEMS[key] = build_problem(desc, robot, roles=("cost",),
                                       constraint_roles=("penalty",))
    problem = _PROBLEMS[key]
    arr = np.load(npz)
    xs = list(arr["xs"])
    us = [u if st.nu else np.zeros(0) for u, st in zip(arr["us"], problem.stages)]
    state = problem.state
    cost, viol, excess = 0.0, 0.0, 0.0
    gaps = [np.abs(state.difference(xs[0], problem.x0)).max()]
    with np.errstate(all="ignore"):
        for k, st in enumerate(problem.stages):
            d = st.create_data()
            st.calc(d, xs[k], us[k])
            cost += d.cost
            gaps.append(np.abs(state.difference(xs[k + 1], d.xnext)).max())
            if st.nc:
                v = np.maximum(d.g - st.g_upper, 0.0) + np.maximum(st.g_lower - d.g, 0.0)
                viol = max(viol, float(v.max()))
            if st.nu:
                e = np.maximum(us[k] - st.u_upper, 0.0) + np.maximum(st.u_lower - us[k], 0.0)
                excess = max(excess, float(e.max()))
        term = problem.terminal
        d = term.create_data()
        term.calc(d, xs[-1])
        cost += d.cost
        if term.nc:
            v = np.maximum(d.g - term.g_upper, 0.0) + np.maximum(term.g_lower - d.g, 0.0)
            viol = max(viol, float(v.max()))
    return {"cost": float(cost), "max_violation": viol, "torque_excess": excess,
            "max_gap": float(max(gaps)), "knots": problem.horizon}


# ----- driver ------------------------------------------------------------------------------------
def run_one(robot, exp, solver, start, repeat, max_seconds) -> dict:
    desc = description_path(robot, exp)
    npz = WORK / f"{robot}_{exp}_{solver}_{start}_{repeat}.npz"
    npz.unlink(missing_ok=True)
    if solver == "csqp":
        guess, _ = write_guess(desc)
        cmd = [str(PEER_PYTHON), str(PEERS / "solve_csqp.py"), "--description", str(desc),
               "--out", str(npz), "--init-npz", str(guess),
               # CSQP returns its iterate before the run is killed (the walks take longer
               # than solve_csqp's default of 280 s)
               "--max-solve-time", f"{max(max_seconds - 20.0, 1.0):g}"]
    else:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(desc), start,
               str(npz)]
    env = dict(os.environ, **{k: "1" for k in THREAD_VARS})
    load = os.getloadavg()[0]
    row = {"robot": robot, "experiment": exp, "solver": solver, "start": start,
           "initial_guess": load_config_guess(),
           "repeat": repeat, "loadavg_1min": load}
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=max_seconds,
                              cwd=ROOT)
    except subprocess.TimeoutExpired:
        row.update(status="timeout", wall_time_s=time.perf_counter() - t0,
                   message=f"killed after {max_seconds:g} s (--max-run-seconds)")
        return row
    wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode or not lines:
        row.update(status="error", wall_time_s=wall,
                   message=(proc.stderr.strip().splitlines() or ["no output"])[-1][:300])
        return row
    out = json.loads(lines[-1])
    row.update(status=out["status"], iterations=out["iterations"],
               solve_time_s=out["solve_time_s"], cpu_time_s=out.get("cpu_time_s", ""),
               warm_start_time_s=out.get("warm_start_time_s", ""),
               warm_start_iterations=out.get("warm_start_iterations", ""),
               wall_time_s=out.get("wall_time_s", wall), solver_reported_cost=out["cost"],
               solver_reported_violation=out.get("max_violation", out.get("constraint_norm", "")),
               kkt=out.get("kkt", ""), qp_iterations=out.get("qp_iterations", ""),
               peak_rss_mb=out["peak_rss_mb"], message=out.get("message", ""),
               primal_tolerance_iteration=out.get("primal_tolerance_iteration", ""),
               primal_tolerance_time_s=out.get("primal_tolerance_time_s", ""),
               al_inner_iterations=(out.get("al_phase") or {}).get("inner_iterations", ""))
    for k in ("primal_tolerance_iteration", "primal_tolerance_time_s"):
        row[k] = "" if row[k] is None else row[k]
    if solver == "csqp":  # the per-iteration history next to the CSV (benchmarks/results/)
        hist = WORK / f"{robot}_{exp}_{solver}_{start}_{repeat}.history.json"
        hist.write_text(json.dumps(out.get("history", [])))
    if solver == "csqp":
        row["settings"] = out.get("settings")
    row.update(evaluate(desc, npz))
    return row


def machine(cmdline, started, ended, csqp_settings) -> dict:
    cpu = cpu_model()
    versions = package_versions()
    peer = subprocess.run([str(PEER_PYTHON), "-c", (
        "import importlib.metadata as m, json; print(json.dumps({n: m.version(n) for n in "
        "('pin', 'crocoddyl', 'mim-solvers', 'example-robot-data', 'numpy', 'proxsuite')}))")],
        capture_output=True, text=True)
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "src"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        rev, dirty = "unknown", ""
    mem = ""
    try:
        mem = Path("/proc/meminfo").read_text().splitlines()[0]
    except OSError:
        pass
    where = subprocess.run([sys.executable, "-c", "import wbto; print(wbto.__file__)"],
                           capture_output=True, text=True).stdout.strip()
    return {"nproc": os.cpu_count(), "cpu_model": cpu, "memory": mem,
            "wbto_imported_from": where, "PYTHONPATH": os.environ.get("PYTHONPATH", ""),
            "platform": platform.platform(), "python": platform.python_version(),
            "versions": versions,
            "peer_versions": json.loads(peer.stdout) if peer.returncode == 0 else peer.stderr,
            "git_revision": rev, "src_modified_in_work_tree": dirty.splitlines(),
            "constrained_config": os.environ.get("WBTO_BENCH_CONSTRAINED_CFG",
                                                 str(CONSTRAINED_CFG)),
            "thread_env": {k: "1" for k in THREAD_VARS}, "command": cmdline,
            "started": started, "ended": ended, "loadavg_end": os.getloadavg(),
            "csqp_settings": csqp_settings}


def _med(values):
    vals = [float(v) for v in values if v not in ("", None)]
    return statistics.median(vals) if vals else float("nan")


def summary(rows) -> str:
    """Markdown table of medians per (problem, solver, start). ``time`` is the solve time
    (wbto: its own solve, for ``warm`` without the penalty warm start, which is the next
    column; CSQP: the whole run to its stop); ``to tol`` is CSQP's time to the first iterate
    within wbto's primal tolerances; the ratios divide wbto's solve time (warm: including the
    penalty warm start) by CSQP cold's full run and by its time to the primal tolerances."""
    groups = {}
    for r in rows:
        groups.setdefault((r["robot"], r["experiment"]), {}).setdefault(
            (r["solver"], r["start"]), []).append(r)
    fmt = lambda v, f: "" if v is None or not np.isfinite(v) else format(v, f)
    out = ["| robot | experiment | solver | start | runs | status | iterations | time (s) "
           "| to tol (s) | warm start (s) | cost | max violation | max gap | peak RSS (MB) "
           "| wbto / CSQP full | wbto / CSQP to tol |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (robot, exp), by in groups.items():
        ref = [r for r in by.get(("csqp", "cold"), []) if r["status"] not in ("timeout", "error")]
        t_full = _med([r.get("solve_time_s") for r in ref])
        t_tol = _med([r.get("primal_tolerance_time_s") for r in ref])
        for key in RUNS:
            rs = by.get(key, [])
            if not rs:
                continue
            statuses = ", ".join(f"{s} x{sum(r['status'] == s for r in rs)}"
                                 for s in sorted({r["status"] for r in rs}))
            ok = [r for r in rs if r["status"] not in ("timeout", "error")]
            if not ok:
                wall = _med([r.get("wall_time_s") for r in rs])
                what = f"> {wall:.0f} (killed)" if any(r["status"] == "timeout" for r in rs) \
                    else "(failed, see message)"
                out.append(f"| {robot} | {exp} | {key[0]} | {key[1]} | {len(rs)} | {statuses} "
                           f"| | {what} | | | | | | | | |")
                continue
            t = _med([r.get("solve_time_s") for r in ok])
            its = _med([r.get("iterations") for r in ok])
            al = _med([r.get("al_inner_iterations") for r in ok])
            it_txt = fmt(its, ".0f") + (f" (+{al:.0f} AL inner)" if np.isfinite(al) else "")
            if key[0] == "csqp":
                pit = _med([r.get("primal_tolerance_iteration") for r in ok])
                tol_txt = fmt(t_tol, ".1f") + (f" (it {pit:.0f})" if np.isfinite(pit) else "")
                r_full = r_tol = ""
            else:
                tol_txt = ""
                # warm: wbto's time including its penalty warm start
                t_all = _med([float(r.get("solve_time_s")) + float(r.get("warm_start_time_s") or 0)
                              for r in ok])
                r_full = fmt(t_all / t_full, ".2f") if np.isfinite(t_full) else ""
                r_tol = fmt(t_all / t_tol, ".2f") if np.isfinite(t_tol) else ""
            warm = fmt(_med([r.get("warm_start_time_s") for r in ok]), ".1f") \
                if key[1] == "warm" else ""
            out.append(
                f"| {robot} | {exp} | {key[0]} | {key[1]} | {len(rs)} | {statuses} | {it_txt} "
                f"| {fmt(t, '.1f')} | {tol_txt} | {warm} "
                f"| {fmt(_med([r.get('cost') for r in ok]), '.8g')} "
                f"| {fmt(_med([r.get('max_violation') for r in ok]), '.1e')} "
                f"| {fmt(_med([r.get('max_gap') for r in ok]), '.1e')} "
                f"| {fmt(_med([r.get('peak_rss_mb') for r in ok]), '.0f')} | {r_full} | {r_tol} |")
    return "\n".join(out)


def read_csv(path) -> list:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "csqp.csv"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-run-seconds", type=float, default=300.0)
    ap.add_argument("--problems", nargs="*", help="robot/experiment (default: the Talos jumps, "
                    "and RH5's when WBTO_RH5_DIR is set)")
    ap.add_argument("--solvers", nargs="*", default=[f"{s}/{t}" for s, t in RUNS],
                    help="subset of csqp/cold wbto/cold wbto/warm")
    ap.add_argument("--skip-after-timeout", action="store_true",
                    help="after a timeout, skip the remaining repeats of that solver/problem")
    ap.add_argument("--constrained-config", default=str(CONSTRAINED_CFG),
                    help="solver config of the wbto runs (default configs/solvers/constrained.yaml)")
    ap.add_argument("--append", action="store_true",
                    help="append to --out (e.g. a second run with other problems/repeats)")
    ap.add_argument("--summary-only", action="store_true")
    ap.add_argument("--worker", nargs=3, metavar=("DESCRIPTION", "START", "NPZ"),
                    help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        print(json.dumps(wbto_worker(*a.worker)), flush=True)
        return 0
    out = Path(a.out)
    if a.summary_only:
        print(summary(read_csv(out)))
        return 0
    os.environ["WBTO_BENCH_CONSTRAINED_CFG"] = str(Path(a.constrained_config).resolve())
    if not PEER_PYTHON.exists():
        sys.exit(f"{PEER_PYTHON} not found: run `bash benchmarks/peers/setup.sh` first")
    probs = ([tuple(p.split("/")) for p in a.problems] if a.problems
             else problems(bool(os.environ.get("WBTO_RH5_DIR"))))
    runs = [tuple(s.split("/")) for s in a.solvers]
    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    rows, skipped, settings = [], set(), None
    out.parent.mkdir(parents=True, exist_ok=True)
    for robot, exp in probs:
        path = write_description(robot, exp)
        print(f"[bench] {robot}/{exp}: description {path.relative_to(ROOT)}", flush=True)
    append = a.append and out.exists()
    previous = read_csv(out) if append else []
    with open(out, "a" if append else "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        if not append:
            writer.writeheader()
        for robot, exp in probs:
            for repeat in range(a.repeats):
                for solver, start in runs:
                    if (robot, exp, solver, start) in skipped:
                        continue
                    row = run_one(robot, exp, solver, start, repeat, a.max_run_seconds)
                    settings = row.pop("settings", None) or settings
                    writer.writerow(row)
                    f.flush()
                    rows.append(row)
                    print(f"[bench] {robot}/{exp} {solver} {start} #{repeat}: {row['status']} "
                          f"it {row.get('iterations', '')} time "
                          f"{row.get('solve_time_s', row.get('wall_time_s')):.2f} s, cost "
                          f"{row.get('cost', float('nan')):.6g}, viol "
                          f"{row.get('max_violation', float('nan')):.1e}, gap "
                          f"{row.get('max_gap', float('nan')):.1e}", flush=True)
                    if row["status"] == "timeout" and a.skip_after_timeout:
                        skipped.add((robot, exp, solver, start))
    meta = machine(" ".join([Path(sys.executable).name] + sys.argv), started,
                   time.strftime("%Y-%m-%dT%H:%M:%S%z"), settings)
    meta["skipped_after_timeout"] = sorted("/".join(s) for s in skipped)
    meta["max_run_seconds"] = a.max_run_seconds
    meta_path = out.with_suffix(".machine.json")
    if append and meta_path.exists():  # one entry per invocation
        old = json.loads(meta_path.read_text())
        meta = {"runs": (old.get("runs") or [old]) + [meta]}
    meta_path.write_text(json.dumps(meta, indent=1))
    print(summary(previous + [{k: ("" if v is None else v) for k, v in r.items()}
                              for r in rows]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
