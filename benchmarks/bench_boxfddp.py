"""wbto's Box-FDDP (mode penalty) against Crocoddyl's on the same problems: per iteration, per
sweep, time to solution, and the scaling in the number of knots (issue 11).

Usage (from the repository root, with the project's venv; the peer venv first, once)::

    bash benchmarks/peers/setup.sh
    .venv/bin/python benchmarks/bench_boxfddp.py [--repeats 3] [--horizons 50 100 200 400] \
        [--problems talos/jump_forward talos/walk_dynamic ...] [--out benchmarks/boxfddp.csv]

Problems: the catalogue's jumps and dynamic walk of Talos (and RH5's with ``WBTO_RH5_DIR``) at
their own horizon, and the Talos forward jump at about ``--horizons`` knots
(:func:`experiment_at`: the same motion with dt = its duration / N). Each description is written once by wbto
(``benchmarks/results/boxfddp/``), with wbto's initial guess of the penalty config (the npz both
sides start from). Runs, interleaved per repeat, each a fresh process with one BLAS thread:

- ``wbto``: ``BoxFDDP`` with ``configs/solvers/penalty.yaml`` (stop 1e-7 on the squared
  projected control gradient, regularisation from 0.1, at most 500 iterations);
- ``wbto_native`` / ``wbto_native_generic``: the compiled core (``backend: native``), with its
  dense backward-pass kernels in the build this CPU selects (``avx2-fma`` where available) or
  forced to the ``generic`` one (``WBTO_NATIVE_ISA=generic``, src/native/dense_kernels.hpp);
- ``crocoddyl``: ``crocoddyl.SolverBoxFDDP`` on croc_problem's ``penalty`` build
  (``benchmarks/peers/solve_boxfddp.py``; stop ``th_stop`` 1e-7 on its own measure, the same
  initial regularisation and budget).

Each run then times one sweep of each part of an iteration at its solution (median of
``--sweeps``): calc (all knots), calc_diff, backward, forward (alpha = 1). wbto's rows also hold
the Pinocchio floor: ``constraintDynamics`` / ``aba`` / ``impulseDynamics`` and their
derivatives alone over all knots (``floor_ms``). Output: ``--out`` (CSV, one row per run),
``<out>.machine.json``, a Markdown table of medians with the ratios wbto / Crocoddyl and the
slope per knot of ms per iteration over the horizons, and ``--figure`` (PNG) of ms per
iteration over N for both. Timings are only comparable within one run: the machine's load is
in each row (``loadavg_1min``).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bench_csqp import PEER_PYTHON, PEERS, PENALTY_CFG, THREAD_VARS, write_guess
from machine_info import cpu_model, package_versions
from timing import median_ms

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / "benchmarks" / "results" / "boxfddp"
SWEEPS = ("calc", "calc_diff", "backward", "forward")
NATIVE_SOLVERS = ("wbto_native", "wbto_native_generic")
FIELDS = (["robot", "experiment", "knots", "solver", "guess", "repeat", "status", "iterations",
           "solve_time_s", "ms_per_iteration", "cost", "stop", "same_test_iterations",
           "same_test_time_s", "within_1e-6_iterations", "within_1e-6_time_s"]
          + [f"sweep_{k}_ms" for k in SWEEPS]
          + ["floor_ms", "cpu_time_s", "peak_rss_mb", "loadavg_1min", "message"])


def default_problems(with_rh5: bool) -> list:
    robots = ["talos"] + (["rh5"] if with_rh5 else [])
    return [(r, e, None) for r in robots for e in ("jump_forward", "jump_vertical",
                                                      "walk_dynamic")]


def experiment_at(exp_cfg: dict, knots: int) -> dict:
    """``exp_cfg`` with about ``knots`` knots over the same motion: ``dt`` = the total duration
    (phases with a duration, and the ballistic flight) / ``knots``, each fixed duration rounded
    to a positive multiple of that ``dt`` (the flight keeps ``duration: ballistic``, its knots
    follow from the height)."""
    from wbto.problems.jump import GRAVITY
    height = float(exp_cfg.get("jump", {}).get("height", 0.0))
    total = sum(2.0 * (2.0 * height / GRAVITY) ** 0.5 if p["duration"] == "ballistic"
                else float(p["duration"]) for p in exp_cfg["phases"] if "duration" in p)
    dt = total / knots
    phases = []
    for phase in exp_cfg["phases"]:
        phase = dict(phase)
        if "duration" in phase and phase["duration"] != "ballistic":
            phase["duration"] = max(1, round(float(phase["duration"]) / dt)) * dt
        phases.append(phase)
    return dict(exp_cfg, dt=dt, phases=phases)


def write_problem(robot: str, experiment: str, knots: int | None,
                  guess: str | None = None) -> tuple[Path, Path]:
    """(description JSON, guess npz) of a problem, ``knots`` None = the config's horizon;
    ``guess`` an initial-guess kind (default: the penalty config's ``initial_guess``)."""
    from wbto.config import check, load_config
    from wbto.pipeline.generate import describe
    rc = load_config(ROOT / "configs" / "robots" / f"{robot}.yaml", "robot")
    ec = load_config(ROOT / "configs" / "experiments" / f"{experiment}.yaml", "experiment")
    if knots is not None:
        ec = check(experiment_at(ec, knots), "experiment")
    desc = describe(rc, ec)
    name = f"{robot}_{experiment}" + ("" if knots is None else f"_N{knots}")
    WORK.mkdir(parents=True, exist_ok=True)
    path = WORK / f"{name}.json"
    path.write_text(json.dumps(desc))
    return path, write_guess(path, guess)[0]


def floor_ms(problem, xs, us, repeats: int) -> float:
    """One sweep of the dynamics and their derivatives alone (Pinocchio), all knots."""
    from wbto.dynamics.contact import contact_dynamics, contact_dynamics_diff
    from wbto.dynamics.impulse import impulse_dynamics, impulse_dynamics_diff
    nq = problem.state.nq
    pairs = []
    for st, x, u in zip(problem.stages, xs, us):
        if st.kind == "contact":
            pairs.append((contact_dynamics, contact_dynamics_diff, st.dynamics,
                          st.dynamics.create_data(), x, u))
        else:
            pairs.append((impulse_dynamics, impulse_dynamics_diff, st.impulse,
                          st.impulse.create_data(), x, None))

    def sweep():
        for f, df, m, d, x, u in pairs:
            if u is None:
                f(m, d, x[:nq], x[nq:])
                df(m, d, x[:nq], x[nq:])
            else:
                f(m, d, x[:nq], x[nq:], u)
                df(m, d, x[:nq], x[nq:], u)
    return median_ms(sweep, repeats)


def wbto_worker(desc_path: str, guess_path: str, sweeps: int, backend: str = "python") -> dict:
    """One wbto solve in this process: ``backend`` python (wbto.solvers.fddp) or native
    (the compiled core, wbto.solvers.native_fddp), then one timed sweep of each part."""
    import resource

    from wbto.config import load_config
    from wbto.problems import build_problem
    from wbto.robots import load_robot
    from wbto.solvers.fddp import BoxFDDP, SolverSettings
    desc = json.loads(Path(desc_path).read_text())
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    problem = build_problem(desc, robot)
    init = np.load(guess_path)
    xs0 = [np.array(x, float) for x in init["xs"]]
    us0 = [np.array(u, float) if st.nu else np.zeros(0)
           for u, st in zip(init["us"], problem.stages)]
    settings = SolverSettings.from_config(dict(load_config(PENALTY_CFG, "solver"),
                                               verbose=False, backend=backend))
    if backend == "native":
        from wbto.problems.native import native_problem
        from wbto.solvers.native_fddp import NativeBoxFDDP
        solver = NativeBoxFDDP(native_problem(problem), settings)
    else:
        solver = BoxFDDP(problem, settings)
    times = []
    ru0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    res = solver.solve(xs0, us0, callback=lambda entry: times.append(time.perf_counter() - t0))
    ru1 = resource.getrusage(resource.RUSAGE_SELF)
    xs, us = res.xs, res.us
    if backend == "native":
        runs = [solver.time_sweeps(xs, us, settings.reg_min) for _ in range(sweeps)]
        out = {f"sweep_{k}_ms": 1e3 * statistics.median(r[k] for r in runs) for k in SWEEPS}
    else:
        fs = [np.zeros(problem.state.ndx) for _ in range(problem.horizon + 1)]
        out = {"sweep_calc_ms": median_ms(lambda: solver._calc(xs, us, solver.datas,
                                                                 solver.terminal_data), sweeps),
               "sweep_calc_diff_ms": median_ms(lambda: solver._calc_diff(xs, us), sweeps)}
        solver._calc_diff(xs, us)
        back = solver._backward(us, fs, settings.reg_min, True)
        out["sweep_backward_ms"] = median_ms(lambda: solver._backward(us, fs, settings.reg_min,
                                                                       True), sweeps)
        out["sweep_forward_ms"] = median_ms(lambda: solver._forward(xs, us, fs, back[2],
                                                                     back[3], 1.0), sweeps)
    out["floor_ms"] = floor_ms(problem, xs, us, sweeps)
    return dict(out, status=res.status, iterations=res.iterations,
                solve_time_s=res.timings["total"], cost=res.cost, stop=res.stop,
                knots=problem.horizon, message=res.message,
                # wbto's own test is the same test: its iterations and time
                wbto_test=({"iterations": res.iterations, "time_s": res.timings["total"]}
                           if res.status == "converged" else None),
                cost_history=[h["cost"] for h in res.history], time_history=times,
                feasible_history=[h["max_gap"] < settings.gap_tolerance for h in res.history],
                cpu_time_s=(ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
                peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)


def wbto_test_on(desc_path: Path, iterates: Path) -> dict | None:
    """wbto's stopping test on Crocoddyl's iterates, evaluated by wbto itself (the NumPy
    reference's backward pass at the smallest regularisation, on wbto's problem): the first
    iterate that is feasible (gaps < gap_tolerance) with sum |P(Qu)|^2 < stop_tolerance, its
    iteration and the time Crocoddyl had taken to reach it."""
    from wbto.config import load_config
    from wbto.problems import build_problem
    from wbto.robots import load_robot
    from wbto.solvers.fddp import BoxFDDP, SolverSettings
    desc = json.loads(Path(desc_path).read_text())
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    problem = build_problem(desc, robot)
    settings = SolverSettings.from_config(dict(load_config(PENALTY_CFG, "solver"),
                                               verbose=False, backend="python"))
    data = np.load(iterates)
    solver = BoxFDDP(problem, settings)
    solver.try_datas = [st.create_data() for st in problem.stages]
    sizes = [st.nu for st in problem.stages]
    for i, (xs_flat, us_flat) in enumerate(zip(data["xs"], data["us"])):
        xs = [np.array(x) for x in xs_flat]
        us, k = [], 0
        for n in sizes:
            us.append(np.array(us_flat[k:k + n]))
            k += n
        solver._calc(xs, us, solver.datas, solver.terminal_data)
        fs = solver._gaps(xs)
        if max(float(np.max(np.abs(f))) for f in fs) >= settings.gap_tolerance:
            continue
        solver._calc_diff(xs, us)
        stop = solver._backward(us, [np.zeros_like(f) for f in fs], settings.reg_min, True)[6]
        if stop < settings.stop_tolerance:
            return {"iterations": i + 1, "time_s": float(data["times"][i]), "stop": stop}
    return None


def within_optimum(group, tol: float = 1e-6) -> None:
    """Per run of one problem: the first feasible iteration (and its time) whose cost is within
    ``tol`` (relative) of the common optimum, the smallest final cost of the converged runs."""
    finals = [float(r["cost"]) for r in group if r.get("status") == "converged"]
    if not finals:
        return
    best = min(finals)
    for r in group:
        costs, times = r.pop("cost_history", []), r.pop("time_history", [])
        feasible = r.pop("feasible_history", [True] * len(costs))
        for i, c in enumerate(costs):
            if feasible[i] and c - best <= tol * abs(best):
                r["within_1e-6_iterations"] = i + 1
                r["within_1e-6_time_s"] = times[i] if i < len(times) else ""
                break


def run_one(solver: str, desc: Path, guess: Path, sweeps: int, max_seconds: float) -> dict:
    env = dict(os.environ, **{v: "1" for v in THREAD_VARS})
    iterates = WORK / f"{desc.stem}.crocoddyl_iterates.npz"
    if solver == "crocoddyl":
        cmd = [str(PEER_PYTHON), str(PEERS / "solve_boxfddp.py"), "--description", str(desc),
               "--init-npz", str(guess), "--sweeps", str(sweeps), "--same-test",
               "--save-iterates", str(iterates)]
    else:  # wbto (the NumPy reference) or wbto_native[_generic] (the compiled core)
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(desc), str(guess),
               str(sweeps), "native" if solver.startswith("wbto_native") else "python"]
        if solver == "wbto_native_generic":  # its dense kernels in the generic build
            env["WBTO_NATIVE_ISA"] = "generic"
    load = os.getloadavg()[0]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=max_seconds,
                              cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"status": "timeout", "loadavg_1min": load}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode or not lines:
        return {"status": "error", "message": (proc.stderr or proc.stdout)[-300:],
                "loadavg_1min": load}
    out = json.loads(lines[-1])
    for k, v in out.pop("sweep_ms", {}).items():
        out[f"sweep_{k}_ms"] = v
    out["ms_per_iteration"] = 1e3 * out["solve_time_s"] / max(int(out["iterations"]), 1)
    met = out.pop("wbto_test", None)
    if solver == "crocoddyl" and iterates.exists():
        met = wbto_test_on(desc, iterates)
    if met:
        out["same_test_iterations"], out["same_test_time_s"] = met["iterations"], met["time_s"]
    out["loadavg_1min"] = load
    return out


def _med(values):
    vals = [float(v) for v in values if v not in ("", None)]
    return statistics.median(vals) if vals else float("nan")


def summary(rows) -> str:
    groups = {}
    for r in rows:
        if not r.get("knots"):  # a run that failed before its problem was built
            continue
        groups.setdefault((r["robot"], r["experiment"], int(r["knots"])), {}).setdefault(
            r["solver"], []).append(r)
    head = ("| robot | experiment | N | solver | runs | status | iterations | solve (s) | "
            "ms / it. | calc_diff / backward / forward / calc (ms) | floor (ms) | cost |")
    out = [head, "|" + "---|" * 12]
    ratios = ["", "| robot | experiment | N | solver | ms / it. / Crocoddyl's | time to solution "
              "at wbto's test / Crocoddyl's | iterations at wbto's test (solver, Crocoddyl) | "
              "time within 1e-6 of the optimum / Crocoddyl's | calc_diff / floor | "
              "cost / Crocoddyl's |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for (robot, exp, n), by in sorted(groups.items()):
        med = {}
        for solver in NATIVE_SOLVERS + ("wbto", "crocoddyl"):
            rs = [r for r in by.get(solver, []) if r.get("status") not in ("error", "timeout")]
            if not rs:
                continue
            m = {"converged": all(r["status"] == "converged" for r in rs)}
            m.update({k: _med(r.get(k) for r in rs) for k in
                 ["iterations", "solve_time_s", "ms_per_iteration", "cost", "floor_ms",
                  "same_test_iterations", "same_test_time_s", "within_1e-6_time_s"]
                 + [f"sweep_{s}_ms" for s in SWEEPS]})
            med[solver] = m
            statuses = sorted({r["status"] for r in rs})
            out.append(f"| {robot} | {exp} | {n} | {solver} | {len(rs)} | {', '.join(statuses)} "
                       f"| {m['iterations']:.0f} | {m['solve_time_s']:.2f} | "
                       f"{m['ms_per_iteration']:.1f} | {m['sweep_calc_diff_ms']:.1f} / "
                       f"{m['sweep_backward_ms']:.1f} / {m['sweep_forward_ms']:.1f} / "
                       f"{m['sweep_calc_ms']:.1f} | "
                       f"{'' if solver == 'crocoddyl' else format(m['floor_ms'], '.1f')} | "
                       f"{m['cost']:.6f} |")
        c = med.get("crocoddyl")
        for solver in ("wbto",) + NATIVE_SOLVERS:
            w = med.get(solver)
            if w is None or c is None:
                continue
            tts = (f"{w['same_test_time_s'] / c['same_test_time_s']:.2f}"
                   if np.isfinite(w["same_test_time_s"]) and np.isfinite(c["same_test_time_s"])
                   else "– (not both met it)")
            opt = (f"{w['within_1e-6_time_s'] / c['within_1e-6_time_s']:.2f}"
                   if np.isfinite(w["within_1e-6_time_s"]) and
                   np.isfinite(c["within_1e-6_time_s"]) else "–")
            ratios.append(f"| {robot} | {exp} | {n} | {solver} | "
                          f"{w['ms_per_iteration'] / c['ms_per_iteration']:.2f} | {tts} | "
                          f"{w['same_test_iterations']:.0f}, {c['same_test_iterations']:.0f} | "
                          f"{opt} | {w['sweep_calc_diff_ms'] / w['floor_ms']:.2f} | "
                          f"{w['cost'] / c['cost']:.8f} |")
    out += ratios
    slopes = []
    for solver in ("wbto", "wbto_native", "crocoddyl"):
        pts = sorted((int(r["knots"]), float(r["ms_per_iteration"])) for r in rows
                     if r["solver"] == solver and r["experiment"] == "jump_forward"
                     and r["robot"] == "talos" and r.get("ms_per_iteration") not in ("", None))
        if len({n for n, _ in pts}) >= 2:
            n, t = np.array(pts).T
            slope, icpt = np.polyfit(n, t, 1)
            slopes.append(f"{solver}: {1e3 * slope:.0f} us per knot per iteration "
                          f"(intercept {icpt:.1f} ms)")
    if slopes:
        out += ["", "Talos forward jump, ms per iteration linear in N: " + "; ".join(slopes)]
    return "\n".join(out)


def figure(rows, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 3.2), dpi=120)
    for solver, style in (("wbto", "o-"), ("wbto_native", "^-"), ("crocoddyl", "s--")):
        pts = {}
        for r in rows:
            if (r["solver"] == solver and r["robot"] == "talos" and r["experiment"] ==
                    "jump_forward" and r.get("ms_per_iteration") not in ("", None)):
                pts.setdefault(int(r["knots"]), []).append(float(r["ms_per_iteration"]))
        if pts:
            n = sorted(pts)
            ax.plot(n, [statistics.median(pts[k]) for k in n], style, label=solver)
    ax.set_xlabel("knots N")
    ax.set_ylabel("ms per iteration (median)")
    ax.set_title("Box-FDDP, Talos forward jump, one thread")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def read_csv(path: Path) -> list:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "boxfddp.csv"))
    ap.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "boxfddp.png"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sweeps", type=int, default=5)
    ap.add_argument("--horizons", nargs="*", type=int, default=[50, 100, 200, 400],
                    help="knot counts of the Talos forward jump (empty: none)")
    ap.add_argument("--problems", nargs="*", help="robot/experiment at its own horizon "
                    "(default: the jumps and the dynamic walk of Talos, and RH5's with "
                    "WBTO_RH5_DIR)")
    ap.add_argument("--solvers", nargs="*", default=["wbto_native", "crocoddyl", "wbto"],
                    help="wbto_native (compiled core), wbto_native_generic (the compiled core "
                    "with its dense kernels' generic build, WBTO_NATIVE_ISA=generic), wbto "
                    "(NumPy reference), crocoddyl")
    ap.add_argument("--guess", choices=("ballistic", "nominal", "rollout"),
                    help="initial guess of both sides (default: configs/solvers/penalty.yaml)")
    ap.add_argument("--max-run-seconds", type=float, default=600.0)
    ap.add_argument("--summary-only", action="store_true")
    ap.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        print(json.dumps(wbto_worker(a.worker[0], a.worker[1], int(a.worker[2]),
                                     *(a.worker[3:4] or ["python"]))), flush=True)
        return 0
    out = Path(a.out)
    if a.summary_only:
        print(summary(read_csv(out)))
        return 0
    if "crocoddyl" in a.solvers and not PEER_PYTHON.exists():
        sys.exit(f"{PEER_PYTHON} not found: run `bash benchmarks/peers/setup.sh` first")
    probs = ([tuple(p.split("/")) + (None,) for p in a.problems] if a.problems is not None
             else default_problems(bool(os.environ.get("WBTO_RH5_DIR"))))
    probs += [("talos", "jump_forward", n) for n in a.horizons]
    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    files = {p: write_problem(*p, guess=a.guess) for p in probs}
    rows = []
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
        writer.writeheader()
        for repeat in range(a.repeats):
            for p in probs:
                group = []
                for solver in a.solvers:
                    row = {"robot": p[0], "experiment": p[1], "solver": solver,
                           "guess": files[p][1].stem.split(".guess_")[-1], "repeat": repeat}
                    row.update(run_one(solver, *files[p], a.sweeps, a.max_run_seconds))
                    row.setdefault("knots", p[2] or "")
                    group.append(row)
                    print(f"[bench] {p[0]}/{p[1]} N={row.get('knots')} {solver} #{repeat}: "
                          f"{row['status']} {row.get('iterations', '')} it., "
                          f"{float(row.get('solve_time_s', 'nan')):.2f} s, "
                          f"{float(row.get('ms_per_iteration', 'nan')):.1f} ms/it., "
                          f"wbto's test met after {row.get('same_test_iterations', '-')} it. / "
                          f"{row.get('same_test_time_s', '-')} s", flush=True)
                within_optimum(group)
                for row in group:
                    rows.append(row)
                    writer.writerow(row)
                f.flush()
    meta = {"nproc": os.cpu_count(), "cpu_model": cpu_model(), "versions": package_versions(),
            "command": " ".join(sys.argv), "started": started,
            "ended": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "loadavg_end": os.getloadavg()}
    Path(str(out) + ".machine.json").write_text(json.dumps(meta, indent=1))
    rows = [r for r in read_csv(out) if r.get("knots")]
    print(summary(rows))
    if a.figure:
        Path(a.figure).parent.mkdir(parents=True, exist_ok=True)
        figure(rows, Path(a.figure))
    return 0


if __name__ == "__main__":
    sys.exit(main())
