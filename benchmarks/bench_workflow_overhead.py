"""The workflow's own overhead: where the Snakemake main process spends its time (issue 26).

Two versions of the workflow (Snakefile + workflow/) are compared in scratch copies of the
project, with the same src/, configs/ and thesis/ (the working tree's):

- ``before``: the workflow at ``--before`` (default 3ffc645, the last commit whose rules take
  the library's source files themselves as input ``code``);
- ``after``: the working tree's workflow (one code stamp file per code group as input ``code``,
  workflow/rules/common.smk ``code_stamp``; docs/workflow.md).

Each run is one Snakemake process (``--driver``) with timers around its phases:

- ``import``: importing Snakemake;
- ``parse``: reading the Snakefile and its includes, with ``validate_all`` (the config
  validation, also on its own line) and the code stamps;
- ``dag``: building the DAG; ``dag_io`` is its part that collects the mtimes and existence of
  every input and output (IOCache.mtime_inventory) and decides what is out of date
  (DAG.update_needrun);
- ``schedule``: everything after the DAG (dry run: listing the jobs; run: selecting, starting
  and finishing the jobs, writing their metadata); ``job_selection``, ``job_finish`` (the
  metadata, with the checksum of every small input) and ``run_wrapper`` are parts of it;
- ``total``: the whole process, wall and CPU; ``cpu_children``: CPU of its child processes (the
  ILP scheduler's CBC solves);
- ``inputs``: the number of input files of all jobs of the DAG (a count, not seconds).

Scenarios, all with ``--cores 2``: ``dry_all`` and ``dry_results`` (``-n all`` / ``-n results``
with nothing built), ``stub_all`` (``all`` executed with every job's script replaced by creating
empty outputs in the Snakemake process: the per-job work of the main process without the jobs'
compute), ``dry_uptodate`` (``-n all`` after ``stub_all``: nothing to do), ``stub_all_greedy``
(``stub_all`` with ``--scheduler greedy``: Snakemake's default job selection solves an ILP with
CBC at every scheduling round). Repeats are
interleaved (before, after, before, ...) after one untimed dry run of each version; the CSV
holds the medians::

    .venv/bin/python benchmarks/bench_workflow_overhead.py --repeats 3 \
        --out benchmarks/workflow_overhead.csv

RH5 is included when its description is found (WBTO_RH5_DIR, else ../shared/robots/rh5).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEFORE = "3ffc645"
SCENARIOS = {
    "dry_all": ["-n", "--cores", "2", "all"],
    "dry_results": ["-n", "--cores", "2", "results"],
    "stub_all": ["--cores", "2", "all"],
    "dry_uptodate": ["-n", "--cores", "2", "all"],
    # as stub_all with Snakemake's greedy job selection instead of its default ILP (CBC)
    "stub_all_greedy": ["--cores", "2", "--scheduler", "greedy", "all"],
}
STUBBED = ("stub_all", "stub_all_greedy")
PHASES = [("import", "s"), ("parse", "s"), ("validate_all", "s"), ("dag", "s"), ("dag_io", "s"),
          ("schedule", "s"), ("job_selection", "s"), ("job_finish", "s"), ("run_wrapper", "s"),
          ("total", "s"), ("total_cpu", "s"), ("cpu_children", "s"), ("jobs", "count"),
          ("inputs", "count")]


# ---------------------------------------------------------------- the timed Snakemake process

def driver(out_path: str, stub: bool, argv: list) -> None:
    """Run Snakemake's command line in this process with timers; write them to ``out_path``."""
    t0, c0 = time.perf_counter(), time.process_time()
    import asyncio
    import atexit
    import functools
    import resource

    timers: dict = {}

    def add(name, wall, cpu):
        entry = timers.setdefault(name, [0.0, 0.0, 0])
        entry[0] += wall
        entry[1] += cpu
        entry[2] += 1

    def timed(owner, attr, name):
        """Time the outermost calls of owner.attr (sync or async) under ``name``."""
        orig = getattr(owner, attr)
        depth = [0]

        def done(t, c):
            depth[0] -= 1
            if depth[0] == 0:
                add(name, time.perf_counter() - t, time.process_time() - c)

        if asyncio.iscoroutinefunction(orig):
            @functools.wraps(orig)
            async def wrapper(*a, **k):
                t, c = time.perf_counter(), time.process_time()
                depth[0] += 1
                try:
                    return await orig(*a, **k)
                finally:
                    done(t, c)
        else:
            @functools.wraps(orig)
            def wrapper(*a, **k):
                t, c = time.perf_counter(), time.process_time()
                depth[0] += 1
                try:
                    return orig(*a, **k)
                finally:
                    done(t, c)
        setattr(owner, attr, wrapper)

    import snakemake.cli as cli
    add("import", time.perf_counter() - t0, time.process_time() - c0)
    import snakemake.executors.local as local
    from snakemake.dag import DAG
    from snakemake.io import IOCache
    from snakemake.persistence import PersistenceBase
    from snakemake.scheduling.job_scheduler import JobScheduler
    from snakemake.workflow import Workflow

    import wbto.config  # the Snakefile imports validate_all from here: patched before parsing

    timed(Workflow, "include", "parse")
    timed(wbto.config, "validate_all", "validate_all")
    timed(Workflow, "_build_dag", "dag")
    timed(IOCache, "mtime_inventory", "dag_inventory")
    timed(DAG, "update_needrun", "dag_needrun")
    timed(Workflow, "execute", "execute")
    timed(JobScheduler, "job_selector", "job_selection")
    timed(PersistenceBase, "finished", "job_finish")

    counts = {}
    orig_build = Workflow._build_dag

    def build_and_count(self, *a, **k):
        result = orig_build(self, *a, **k)
        jobs = list(self.dag.jobs)
        counts["jobs"] = len(jobs)
        counts["inputs"] = sum(len(job.input) for job in jobs)
        return result

    Workflow._build_dag = build_and_count

    if stub:  # every job creates its (empty) outputs instead of running its script or shell
        from snakemake.benchmark import benchmarked
        orig_run_wrapper = local.run_wrapper

        def touch(output):
            for f in output:
                Path(f).parent.mkdir(parents=True, exist_ok=True)
                if "." in Path(f).name:
                    Path(f).write_bytes(b"")
                else:  # a directory() output
                    Path(f).mkdir(parents=True, exist_ok=True)

        class StubRule:
            def __init__(self, rule):
                self._rule = rule

            def __getattr__(self, name):
                return getattr(self._rule, name)

            @property
            def run_func(self):
                def run(input, output, params, wildcards, threads, resources, log, rule,
                        conda_env, container_img, singularity_args, use_singularity,
                        env_modules, bench_record, *rest):
                    with benchmarked(os.getpid(), bench_record):  # as a script's child would
                        touch(output)
                return run

        def run_wrapper(job_rule, *a, **k):
            t, c = time.perf_counter(), time.process_time()
            try:
                return orig_run_wrapper(StubRule(job_rule), *a, **k)
            finally:
                add("run_wrapper", time.perf_counter() - t, time.process_time() - c)

        local.run_wrapper = run_wrapper

    def dump():
        out = {name: {"wall": w, "cpu": c, "calls": n} for name, (w, c, n) in timers.items()}
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        out["total"] = {"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0,
                        "children_cpu": children.ru_utime + children.ru_stime}
        out["counts"] = counts
        Path(out_path).write_text(json.dumps(out, indent=1))

    atexit.register(dump)
    sys.argv = ["snakemake", *argv]
    cli.main()


# ---------------------------------------------------------------- the comparison

def phases(raw: dict) -> dict:
    """{phase: value} of one run (seconds, counts)."""
    def wall(name):
        return raw.get(name, {}).get("wall", 0.0)

    execute, dag = wall("execute"), wall("dag")
    return {
        "import": wall("import"), "parse": wall("parse"), "validate_all": wall("validate_all"),
        "dag": dag, "dag_io": wall("dag_inventory") + wall("dag_needrun"),
        "schedule": execute - dag, "job_selection": wall("job_selection"),
        "job_finish": wall("job_finish"), "run_wrapper": wall("run_wrapper"),
        "total": raw["total"]["wall"], "total_cpu": raw["total"]["cpu"],
        "cpu_children": raw["total"]["children_cpu"],
        "jobs": raw["counts"].get("jobs", 0), "inputs": raw["counts"].get("inputs", 0),
    }


def project_files(rev: str | None, dest: Path) -> None:
    """Snakefile + workflow/ at ``rev`` (None: the working tree), with the working tree's src/,
    configs/, thesis/ and CMakeLists.txt."""
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build", "*.so")
    for name in ("src", "configs", "thesis"):
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    if (ROOT / "CMakeLists.txt").is_file():
        shutil.copy2(ROOT / "CMakeLists.txt", dest / "CMakeLists.txt")
    if rev is None:
        shutil.copy2(ROOT / "Snakefile", dest / "Snakefile")
        shutil.copytree(ROOT / "workflow", dest / "workflow", ignore=ignore)
    else:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "Snakefile",
                                  "workflow"], check=True, capture_output=True).stdout
        with tarfile.open(fileobj=BytesIO(archive)) as tar:
            tar.extractall(dest, filter="data")


def run_once(work: Path, scenario: str, env: dict, log: Path) -> dict:
    if scenario != "dry_uptodate":  # nothing built
        for name in ("data", "figures", "logs", "thesis/generated", "thesis/build",
                     ".snakemake/metadata", ".snakemake/incomplete"):
            shutil.rmtree(work / name, ignore_errors=True)
    out = work / f".bench-{scenario}.json"
    cmd = [sys.executable, str(Path(__file__).resolve()), "--driver", str(out),
           *(["--stub"] if scenario in STUBBED else []), "--", *SCENARIOS[scenario]]
    with open(log, "a") as f:
        rc = subprocess.run(cmd, cwd=work, env=env, stdout=f, stderr=subprocess.STDOUT).returncode
    if rc:
        raise SystemExit(f"{scenario} failed in {work} (see {log})")
    return phases(json.loads(out.read_text()))


def rh5_dir() -> str | None:
    env = os.environ.get("WBTO_RH5_DIR")
    default = ROOT.parent / "shared" / "robots" / "rh5"
    path = Path(env) if env else default
    return str(path.resolve()) if path.is_dir() else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", default=BEFORE, help="git revision of the old workflow")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks/workflow_overhead.csv")
    parser.add_argument("--keep", action="store_true", help="keep the scratch copies")
    args = parser.parse_args()

    scratch = Path(tempfile.mkdtemp(prefix="wbto-overhead-"))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    rh5 = rh5_dir()
    env["WBTO_RH5_DIR"] = rh5 or str(scratch / "no-rh5")
    variants = {"before": args.before, "after": None}
    works = {}
    for name, rev in variants.items():
        works[name] = scratch / name
        works[name].mkdir()
        project_files(rev, works[name])
    log = scratch / "snakemake.log"
    results = {(s, v): [] for s in args.scenarios for v in variants}
    try:
        for name in variants:  # untimed: compiled bytecode and the page cache warm, stamps made
            run_once(works[name], "dry_results", env, log)
        for repeat in range(args.repeats):
            for scenario in args.scenarios:
                for name in variants:  # interleaved: before, after, before, after, ...
                    r = run_once(works[name], scenario, env, log)
                    results[scenario, name].append(r)
                    print(f"repeat {repeat + 1} {scenario:12s} {name:6s} total {r['total']:6.2f}"
                          f" s, cpu {r['total_cpu']:6.2f} s, {r['jobs']} jobs, "
                          f"{r['inputs']} inputs", flush=True)
    finally:
        if not args.keep:
            shutil.rmtree(scratch, ignore_errors=True)

    rows = []
    for scenario in args.scenarios:
        for phase, unit in PHASES:
            b = statistics.median(r[phase] for r in results[scenario, "before"])
            a = statistics.median(r[phase] for r in results[scenario, "after"])
            if unit == "s" and b < 0.005 and a < 0.005:
                continue  # a phase this scenario does not have
            rows.append({"scenario": scenario, "phase": phase, "unit": unit,
                         "before": round(b, 3), "after": round(a, 3),
                         "saved": round(b - a, 3),
                         "saved_pct": round(100 * (b - a) / b, 1) if b else "",
                         "repeats": args.repeats})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out} (before = {args.before}, RH5 {'included' if rh5 else 'absent'}, "
          f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--driver":
        rest = sys.argv[3:]
        stub = bool(rest) and rest[0] == "--stub"
        rest = rest[1:] if stub else rest
        driver(sys.argv[2], stub, rest[1:] if rest[:1] == ["--"] else rest)
    else:
        main()
