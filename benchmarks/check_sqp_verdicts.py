"""The SQP's verdicts on the limit study's points against the verdicts recorded for them.

Usage (project venv, the compiled core built; the problems and penalty plans of the points built
first, as for ``bench_sqp_sweep.py``)::

    python benchmarks/check_sqp_verdicts.py [--expected benchmarks/sqp_verdicts.csv] \
        [--robots talos rh5] [--out benchmarks/sqp_verdicts_check.csv]

Each row of ``--expected`` (robot, point, start, max_iterations, verdict, source) is solved as
``bench_sqp_sweep.py`` solves it (every limit hard, compiled knots and QP, from the point's
penalty plan or cold from an initial guess) and its verdict compared with ``verdict`` (the
SQP's measured verdicts, ``source`` saying where from and which the stagewise solver shares;
no exact answer is known for a robot point: an ``infeasible`` is a local certificate,
docs/solver.md). One CSV
row per solve in ``--out``; exit status 1 when a verdict differs, so that a solver change that
flips one is seen. A regression check, not a timed test: the points take 0.5-6 minutes each,
more than the test suite's budget (tests/test_sqp.py holds the small catalogue).
"""
from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sqp_sweep import ROOT, load_point, revision  # noqa: E402

FIELDS = ("robot", "point", "start", "expected", "verdict", "agrees", "status", "iterations",
          "time_s", "max_violation", "revision")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--expected", type=Path, default=ROOT / "benchmarks" / "sqp_verdicts.csv")
    ap.add_argument("--robots", nargs="+", default=None, help="only these robots' rows")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "sqp_verdicts_check.csv")
    args = ap.parse_args()
    from wbto.solvers.sqp import SQPSettings, WholeHorizonSQP
    rows = [r for r in csv.DictReader(open(args.expected))
            if args.robots is None or r["robot"] in args.robots]
    if not rows:
        raise SystemExit(f"{args.expected}: no rows for robots {args.robots}")
    rev, failed = revision(), []
    with open(args.out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, FIELDS)
        writer.writeheader()
        for r in rows:
            prob, xs, us = load_point(r["robot"], r["point"], r["start"])
            t0 = time.perf_counter()
            res = WholeHorizonSQP(prob, SQPSettings(
                max_iterations=int(r["max_iterations"]))).solve(xs, us)
            got = res.diagnostics["verdict"]["verdict"]
            row = dict(robot=r["robot"], point=r["point"], start=r["start"],
                       expected=r["verdict"], verdict=got, agrees=got == r["verdict"],
                       status=res.status, iterations=res.iterations,
                       time_s=round(time.perf_counter() - t0, 3),
                       max_violation=res.diagnostics["max_violation"], revision=rev)
            writer.writerow(row)
            fh.flush()
            if got != r["verdict"]:
                failed.append(f"{r['robot']} {r['point']} ({r['start']}): {got}, expected "
                              f"{r['verdict']}")
            print(f"{r['robot']} {r['point']} {r['start']}: {got} (expected {r['verdict']}), "
                  f"{res.iterations} it., {row['time_s']:.1f} s", flush=True)
    for line in failed:
        print(f"verdict changed: {line}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
