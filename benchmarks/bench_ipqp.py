"""The whole-horizon QP's interior point (wbto.solvers.ipqp, compiled twin src/native/ipqp.cpp)
on the QPs of real SQP iterations of a sweep point.

Usage (project venv, the compiled core built; the point's problem and penalty plan as for
benchmarks/bench_sqp_sweep.py, or ``--generate``)::

    python benchmarks/bench_ipqp.py --robot rh5 --point jump_vertical@height=0.2 \
        [--sqp-iterations 6] [--repeats 3] [--out benchmarks/ipqp_rh5.csv]

The SQP of mode constrained (configs/solvers/constrained.yaml, a sweep point's settings) runs
``--sqp-iterations`` iterations from the point's penalty plan and every QP it solves is kept.
Each QP is then solved again, in one run side by side, by the compiled interior point with
each ISA of its dense kernels (``generic``, ``avx2-fma`` where the CPU has it; one subprocess
per ISA, as ``WBTO_NATIVE_ISA`` is read once per process) and two settings: those of the
config (``config``) and the ones before 2026-12-24 night (``before``: stall after 10
iterations, at most 100). One CSV row per QP, ISA and settings: iterations, status, the median
time of ``--repeats`` solves, time per interior-point iteration, objective, the largest
difference of its steps du from the ``before`` solve of the same ISA (relative to the largest
|du|) and the load average.
"""
from __future__ import annotations

import argparse
import csv
import os
import pickle
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
FIELDS = ("robot", "point", "qp", "kind", "isa", "settings", "iterations", "status", "time_s",
          "ms_per_iteration", "objective", "du_difference", "loadavg_1min", "revision")
BEFORE = {"stall_iterations": 10, "max_iterations": 100}


def capture(robot: str, point: str, sqp_iterations: int, generate: bool) -> list:
    """[(knots, settings)] of the QPs the SQP solves in its first ``sqp_iterations``."""
    from bench_sqp_sweep import load_point
    from wbto.config import load_config
    from wbto.pipeline.solve import for_description
    from wbto.solvers.sqp import SQPSettings, WholeHorizonSQP
    cfg = for_description(load_config(ROOT / "configs" / "solvers" / "constrained.yaml",
                                      "solver"), {"sweep": {"point": "any"}})
    prob, xs, us = load_point(robot, point, "penalty", generate)
    sqp = WholeHorizonSQP(prob, replace(SQPSettings.from_config(cfg),
                                        max_iterations=sqp_iterations, verbose=False))
    solve, kept = sqp._solve_qp, []

    def keep(knots, settings=None):
        kept.append((knots, settings))
        return solve(knots, settings)

    sqp._solve_qp = keep
    sqp.solve(xs, us)
    print(f"{robot} {point}: {len(kept)} QPs of {sqp_iterations} SQP iterations, "
          f"{len(kept[0][0])} knots", flush=True)
    return kept


def time_all(qps_file: str, repeats: int) -> list:
    """Rows (without robot, point, revision) of every kept QP with this process's ISA."""
    from wbto import native
    from wbto.solvers.native_ipqp import solve_lq_qp_native
    isa = native.load().dense_isa()
    with open(qps_file, "rb") as fh:
        qps = pickle.load(fh)
    rows = []
    for i, (knots, settings) in enumerate(qps):
        kind = "feasibility" if all(not np.any(kn.q) for kn in knots) else "priced"
        ref = None
        for name, change in (("before", BEFORE), ("config", {})):
            st = replace(settings, **change)
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                res = solve_lq_qp_native(knots, st)
                times.append(time.perf_counter() - t0)
            ref = ref or res
            scale = max(float(np.max(np.abs(d), initial=0.0)) for d in ref.du) or 1.0
            diff = max(float(np.max(np.abs(a - b), initial=0.0)) for a, b in zip(res.du, ref.du))
            med = float(np.median(times))
            rows.append(dict(qp=i, kind=kind, isa=isa, settings=name, iterations=res.iterations,
                             status=res.status, time_s=round(med, 4),
                             ms_per_iteration=round(1e3 * med / max(res.iterations, 1), 2),
                             objective=res.objective, du_difference=diff / scale,
                             loadavg_1min=os.getloadavg()[0]))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="rh5")
    ap.add_argument("--point", default="jump_vertical@height=0.2")
    ap.add_argument("--sqp-iterations", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--generate", action="store_true",
                    help="generate the problem from configs/ (not data/problems/)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "ipqp.csv")
    ap.add_argument("--time-only", default=None, help=argparse.SUPPRESS)  # a subprocess
    args = ap.parse_args()
    if args.time_only:
        sys.stdout.buffer.write(pickle.dumps(time_all(args.time_only, args.repeats)))
        return
    from bench_sqp_sweep import revision
    from wbto import native
    rev = revision()
    isas = list(native.load().dense_isas())
    with tempfile.TemporaryDirectory() as tmp:
        qps_file = str(Path(tmp) / "qps.pkl")
        with open(qps_file, "wb") as fh:
            pickle.dump(capture(args.robot, args.point, args.sqp_iterations, args.generate), fh)
        with open(args.out, "w", newline="") as out:
            writer = csv.DictWriter(out, FIELDS)
            writer.writeheader()
            for isa in isas:
                env = dict(os.environ, WBTO_NATIVE_ISA=isa)
                done = subprocess.run([sys.executable, __file__, "--time-only", qps_file,
                                       "--repeats", str(args.repeats)], env=env, check=True,
                                      capture_output=True)
                for row in pickle.loads(done.stdout):
                    writer.writerow(dict(row, robot=args.robot, point=args.point, revision=rev))
                    print(f"{isa:9s} QP {row['qp']:2d} {row['kind']:11s} {row['settings']:6s}: "
                          f"{row['iterations']:3d} it. {row['status']:14s} {row['time_s']:.3f} s "
                          f"({row['ms_per_iteration']:.1f} ms/it.), du diff "
                          f"{row['du_difference']:.1e}", flush=True)


if __name__ == "__main__":
    main()
