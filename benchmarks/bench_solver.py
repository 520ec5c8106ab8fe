"""Solver benchmark: the forward jump on Talos at several horizons, modes penalty and constrained.

Usage (from the repository root, with the project's venv)::

    python benchmarks/bench_solver.py [--out benchmarks/results/solver.csv] [--repeats 3]
                                      [--horizons 50 100 200 400] [--max-run-seconds 180]

The experiment ``configs/experiments/jump_forward.yaml`` keeps its total time (0.9 s) and its
phase structure; for a target of ``n`` knots the time step is ``dt = 0.9 / n`` and every phase
duration is rounded to a positive multiple of ``dt`` (the impulse phase is one knot without a
duration), so the actual horizon ``N`` and the total time ``T`` deviate slightly from the target;
both are recorded. Each run (one mode, one horizon, one repeat) is executed in a fresh Python
process, so that its peak RSS (``resource.getrusage``) belongs to that run alone. Inputs are fixed
and the solvers deterministic: repeats differ in timing only.

Output: one CSV row per run (``--out``), a side JSON ``<out>.machine.json`` with the machine and
package versions, and a summary table of medians per (mode, knots) on stdout (Markdown).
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

ROOT = Path(__file__).resolve().parents[1]
ROBOT_CFG = ROOT / "configs" / "robots" / "talos.yaml"
EXPERIMENT_CFG = ROOT / "configs" / "experiments" / "jump_forward.yaml"
SOLVER_CFG = {m: ROOT / "configs" / "solvers" / f"{m}.yaml" for m in ("penalty", "constrained")}
TOTAL_TIME = 0.9  # (s) of the forward jump
MODES = ("penalty", "constrained")
SPLIT = ("calc", "calc_diff", "backward", "forward", "qp")

FIELDS = ["robot", "experiment", "mode", "knots_target", "knots", "dt", "duration_s", "repeat",
          "status", "iterations", "warm_start_status", "warm_start_iterations", "qp_iterations",
          "cost", "max_gap", "max_violation", "solve_time_s", "solve_time_incl_warm_start_s",
          "warm_start_time_s", "wall_time_s", "ms_per_iteration"]
FIELDS += [f"ms_per_iteration_{k}" for k in SPLIT]
FIELDS += ["cpu_time_s", "peak_rss_mb", "rss_before_solve_mb", "loadavg_1min", "blas_threads",
           "message"]
# BLAS threads of the worker processes: the matrices are small (ndx = 52 on Talos arms_free), and
# multi-threaded OpenBLAS spinning against other processes on a small machine inflates wall
# times several-fold; one thread makes the timings reproducible.
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


# ----- problem at a horizon ------------------------------------------------------------------------
def experiment_at(exp_cfg: dict, knots: int) -> dict:
    """``exp_cfg`` with ``dt = TOTAL_TIME / knots`` and every duration a positive multiple of dt."""
    dt = TOTAL_TIME / knots
    phases = []
    for phase in exp_cfg["phases"]:
        phase = dict(phase)
        if not phase.get("impulse", False):
            n = max(1, round(float(phase["duration"]) / dt))
            phase["duration"] = n * dt  # exact product: round(duration / dt) == n
        phases.append(phase)
    return dict(exp_cfg, dt=dt, phases=phases)


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


def worker(mode: str, knots: int, repeat: int) -> dict:
    """One run in this (fresh) process; returns its CSV row."""
    from wbto.config import check, load_config
    from wbto.pipeline.generate import describe
    from wbto.pipeline.solve import solve_description

    robot_cfg = load_config(ROBOT_CFG, "robot")
    exp_cfg = check(experiment_at(load_config(EXPERIMENT_CFG, "experiment"), knots), "experiment")
    from wbto.config.validate import _check_phases  # the multiples-of-dt rule of validate_all
    _check_phases(exp_cfg, f"{EXPERIMENT_CFG.name} at {knots} knots")
    solver_cfg = dict(load_config(SOLVER_CFG[mode], "solver"), verbose=False)
    desc = describe(robot_cfg, exp_cfg)
    rss_before = _rss_mb()
    load = os.getloadavg()[0]
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    start = time.perf_counter()
    _, problem, result = solve_description(desc, solver_cfg)
    wall = time.perf_counter() - start
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    tm = result.timings
    iters = max(result.iterations, 1)  # as in wbto.pipeline.solve.results
    warm = getattr(result, "warm_start", None)
    warm_time = warm["solve_time_s"] if warm else 0.0
    durations = [p["duration"] for p in exp_cfg["phases"] if "duration" in p]
    row = dict(
        robot=desc["robot"]["name"], experiment=desc["experiment"], mode=mode,
        knots_target=knots, knots=problem.horizon, dt=exp_cfg["dt"],
        duration_s=round(sum(durations), 9), repeat=repeat, status=result.status,
        iterations=result.iterations,
        warm_start_status=warm["status"] if warm else "",
        warm_start_iterations=warm["iterations"] if warm else "",
        qp_iterations=getattr(result, "qp_iterations", ""),
        cost=result.cost, max_gap=result.max_gap,
        max_violation=getattr(result, "max_violation", ""),
        solve_time_s=tm["total"], solve_time_incl_warm_start_s=tm["total"] + warm_time,
        warm_start_time_s=warm_time if warm else "", wall_time_s=wall,
        ms_per_iteration=1e3 * tm["total"] / iters,
        cpu_time_s=cpu, peak_rss_mb=_rss_mb(), rss_before_solve_mb=rss_before,
        loadavg_1min=load, blas_threads=os.environ.get("OPENBLAS_NUM_THREADS", ""),
        message=result.message)
    for k in SPLIT:
        row[f"ms_per_iteration_{k}"] = 1e3 * tm[k] / iters if k in tm else ""
    return row


# ----- machine ---------------------------------------------------------------------------------------
def machine() -> dict:
    cpu = cpu_model()
    versions = package_versions()
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        rev = "unknown"
    threads = {k: os.environ.get(k) for k in THREAD_VARS}
    return {"nproc": os.cpu_count(), "cpu_model": cpu, "platform": platform.platform(),
            "python": platform.python_version(), "versions": versions, "git_revision": rev,
            "thread_env": threads}


# ----- driver ------------------------------------------------------------------------------------------
def run_one(mode: str, knots: int, repeat: int, blas_threads: int) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", mode, str(knots),
           str(repeat)]
    env = dict(os.environ)
    if blas_threads > 0:
        env.update({k: str(blas_threads) for k in THREAD_VARS})
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"run {mode}/{knots}/{repeat} failed:\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def median(rows, key):
    vals = [float(r[key]) for r in rows if r.get(key) not in ("", None)]
    return statistics.median(vals) if vals else float("nan")


def summary(rows) -> str:
    """Markdown table of medians per (mode, knots) and the constrained/penalty ratios."""
    keys = sorted({(int(r["knots_target"]), int(r["knots"]), float(r["dt"])) for r in rows})
    lines = ["| knots N | dt (s) | mode | runs | status | iterations (warm start) | QP iters | "
             "solve (s) | incl. warm start (s) | CPU (s) | ms/iter | calc_diff | backward | forward | qp "
             "| peak RSS (MB) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ratios = ["| knots N | constrained/penalty, time incl. warm start | same, CPU time | "
              "constrained own solve / penalty | constrained/penalty, ms/iter |",
              "|---|---|---|---|---|"]
    for target, n, dt in keys:
        by_mode = {}
        for mode in MODES:
            sel = [r for r in rows if r["mode"] == mode and int(r["knots_target"]) == target]
            if not sel:
                continue
            by_mode[mode] = sel
            status = "/".join(sorted({r["status"] for r in sel}))
            it = f"{median(sel, 'iterations'):g}"
            if mode == "constrained":
                it += f" ({median(sel, 'warm_start_iterations'):g})"
            qp = f"{median(sel, 'qp_iterations'):g}" if mode == "constrained" else "–"
            split = " | ".join(
                (f"{median(sel, f'ms_per_iteration_{k}'):.1f}"
                 if sel[0].get(f"ms_per_iteration_{k}") not in ("", None) else "–")
                for k in ("calc_diff", "backward", "forward", "qp"))
            lines.append(
                f"| {n} | {dt:.5g} | {mode} | {len(sel)} | {status} | {it} | {qp} | "
                f"{median(sel, 'solve_time_s'):.2f} | "
                f"{median(sel, 'solve_time_incl_warm_start_s'):.2f} | "
                f"{median(sel, 'cpu_time_s'):.2f} | {median(sel, 'ms_per_iteration'):.1f} | {split} | "
                f"{median(sel, 'peak_rss_mb'):.0f} |")
        if len(by_mode) == 2:
            p, c = by_mode["penalty"], by_mode["constrained"]
            ratios.append(
                f"| {n} | {median(c, 'solve_time_incl_warm_start_s') / median(p, 'solve_time_s'):.2f}"
                f" | {median(c, 'cpu_time_s') / median(p, 'cpu_time_s'):.2f}"
                f" | {median(c, 'solve_time_s') / median(p, 'solve_time_s'):.3f}"
                f" | {median(c, 'ms_per_iteration') / median(p, 'ms_per_iteration'):.2f} |")
    return "\n".join(lines) + "\n\n" + "\n".join(ratios)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "solver.csv"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--horizons", type=int, nargs="+", default=[50, 100, 200, 400])
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    ap.add_argument("--max-run-seconds", type=float, default=180.0,
                    help="after a first repeat slower than this (wall time of one run), the "
                         "remaining repeats of that horizon are skipped")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="OMP/OPENBLAS/MKL_NUM_THREADS of the worker processes (0: inherit)")
    ap.add_argument("--worker", nargs=3, metavar=("MODE", "KNOTS", "REPEAT"),
                    help=argparse.SUPPRESS)
    ap.add_argument("--summary-only", action="store_true",
                    help="print the summary of an existing --out CSV")
    args = ap.parse_args(argv)

    if args.worker:
        mode, knots, repeat = args.worker
        print(json.dumps(worker(mode, int(knots), int(repeat))), flush=True)
        return 0

    out = Path(args.out)
    if args.summary_only:
        with out.open() as fh:
            print(summary(list(csv.DictReader(fh))))
        return 0
    out.parent.mkdir(parents=True, exist_ok=True)
    info = machine()
    info.update(command=" ".join([Path(sys.executable).name, *sys.argv]),
                started=time.strftime("%Y-%m-%dT%H:%M:%S%z"), horizons=args.horizons,
                repeats=args.repeats, max_run_seconds=args.max_run_seconds,
                blas_threads_workers=args.blas_threads, loadavg_start=os.getloadavg(),
                skipped=[])
    side = out.with_suffix(".machine.json")
    side.write_text(json.dumps(info, indent=2))
    print(f"[bench] {info['cpu_model']}, {info['nproc']} CPUs, python {info['python']}, "
          f"{info['versions']}", flush=True)
    rows = []
    with out.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        for knots in args.horizons:
            slow = False
            for repeat in range(args.repeats):
                if slow:
                    note = (f"{knots} knots: repeats {repeat}..{args.repeats - 1} skipped (first "
                            f"run slower than {args.max_run_seconds:g} s)")
                    print(f"[bench] {note}", flush=True)
                    info["skipped"].append(note)
                    break
                for mode in args.modes:
                    t0 = time.perf_counter()
                    row = run_one(mode, knots, repeat, args.blas_threads)
                    elapsed = time.perf_counter() - t0
                    writer.writerow(row)
                    fh.flush()
                    rows.append({k: str(v) for k, v in row.items()})
                    extra = (f" (warm start {row['warm_start_iterations']} it, "
                             f"{row['warm_start_time_s']:.1f} s; {row['qp_iterations']} QP it)"
                             if mode == "constrained" else "")
                    print(f"[bench] {mode:11s} N={row['knots']:4d} dt={row['dt']:.5f} "
                          f"rep {repeat}: {row['status']} in {row['iterations']} it{extra}, "
                          f"solve {row['solve_time_s']:.2f} s, incl. warm start "
                          f"{row['solve_time_incl_warm_start_s']:.2f} s, "
                          f"{row['ms_per_iteration']:.1f} ms/it, cpu {row['cpu_time_s']:.1f} s, "
                          f"load {row['loadavg_1min']:.1f}, peak RSS "
                          f"{row['peak_rss_mb']:.0f} MB, process {elapsed:.1f} s", flush=True)
                    if repeat == 0 and row["wall_time_s"] > args.max_run_seconds:
                        slow = True
    info["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    info["loadavg_end"] = os.getloadavg()
    side.write_text(json.dumps(info, indent=2))
    print(f"[bench] rows -> {out}, machine -> {side}\n", flush=True)
    print(summary(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
