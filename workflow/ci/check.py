"""`make check`: rebuild the CI profile and check plans, figure numbers, figure images and thesis.

    workflow/ci/check.sh             # build (incremental) + every check; exit 1 on a failure
    workflow/ci/check.sh --update    # build + rewrite tests/expected/ and tests/baselines/
    workflow/ci/check.sh --fresh     # start from an empty build/ci/ (a from-scratch rebuild)
    workflow/ci/check.sh --no-build  # only the checks, on what build/ci/ holds

The project (tracked and untracked, not ignored files) is copied to ``build/ci/work`` and the
workflow is run there with ``--configfile configs/ci/config.yaml`` (the CI profile), twice:
first without RH5 (its figures removed; thesis checked), then with RH5 if its description is on
this machine (everything; thesis checked again). Then:

1. plans: status, ``task_achieved``, ``max_violation`` per kind, ``physics_check.passed``,
   touchdown and final state of every solution JSON (limits: ``configs/ci/check.yaml``);
2. numbers: every figure sidecar (``figures/**/*.json``) and table CSV
   (``thesis/generated/**/*.csv``, not ``timings/``) against ``tests/expected/`` (same relative
   path) with a relative/absolute tolerance;
3. images: the baseline figures of ``check.yaml`` rendered to PNG (pdftoppm, fixed dpi) against
   ``tests/baselines/`` by RMS (``matplotlib.testing.compare.compare_images``); a failure leaves
   ``*-failed-diff.png`` in ``build/ci/png/``;
4. thesis: no undefined reference, no missing file, no skipped figure/table beyond the allowed
   ones, at most ``overfull_budget`` overfull boxes; with and without RH5;
5. report: ``make report`` on the build (``build/ci/report.html``) holds every figure PDF,
   every table page, the run-time and provenance pages and the thesis PDF.

The report is printed and written to ``build/ci/report.json``.
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
EXPECTED = ROOT / "tests" / "expected"
BASELINES = ROOT / "tests" / "baselines"
CHECK_CFG = ROOT / "configs" / "ci" / "check.yaml"
PROFILE = "configs/ci/config.yaml"
NO_RH5 = "/nonexistent/wbto-ci-without-rh5"  # WBTO_RH5_DIR that makes RH5 unavailable


# --- 2. numbers -------------------------------------------------------------------------------

def _as_number(value):
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        text = value.strip().strip("$")
        m = re.fullmatch(r"(-?[0-9.]+)\s*\\times\s*10\^\{(-?[0-9]+)\}", text)
        if m:
            return float(m.group(1)) * 10.0 ** int(m.group(2))
        try:
            return float(text)
        except ValueError:
            return None
    return None


def compare_values(expected, actual, rtol=1e-2, atol=1e-6, path="", ignore=(),
                   key_atol=None) -> list:
    """Differences between two JSON-like values, as 'path: expected X, got Y' lines.

    Numbers (and numeric strings, e.g. table cells '0.123' or '$1.2 \\times 10^{-3}$') within
    ``atol + rtol |expected|``; everything else equal; dict keys and list lengths must match.
    ``key_atol``: an absolute tolerance for the numbers below a key of that name (e.g. ``Fy``:
    tangential forces of a symmetric jump are round-off, whose relative error means nothing).
    """
    key_atol = key_atol or {}
    for part in reversed(path.split("/")):
        if part in key_atol:
            atol = max(atol, float(key_atol[part]))
            break
    if path.rsplit("/", 1)[-1] in ignore:
        return []
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = []
        for key in sorted(set(expected) | set(actual), key=str):
            sub = f"{path}/{key}"
            if key in ignore:
                continue
            if key not in actual:
                out.append(f"{sub}: missing (expected {json.dumps(expected[key])[:60]})")
            elif key not in expected:
                out.append(f"{sub}: unexpected key (got {json.dumps(actual[key])[:60]})")
            else:
                out += compare_values(expected[key], actual[key], rtol, atol, sub, ignore,
                                      key_atol)
        return out
    if isinstance(expected, list) and isinstance(actual, list):
        if len(expected) != len(actual):
            return [f"{path}: expected {len(expected)} entries, got {len(actual)}"]
        out = []
        for i, (e, a) in enumerate(zip(expected, actual)):
            out += compare_values(e, a, rtol, atol, f"{path}[{i}]", ignore, key_atol)
        return out
    e, a = _as_number(expected), _as_number(actual)
    if e is not None and a is not None and not isinstance(expected, bool):
        if math.isclose(e, a, rel_tol=rtol, abs_tol=atol) or (math.isnan(e) and math.isnan(a)):
            return []
        return [f"{path or '/'}: expected {expected!r}, got {actual!r}"]
    if expected != actual:
        return [f"{path or '/'}: expected {expected!r}, got {actual!r}"]
    return []


_NUMBER = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")


def compare_cell_numbers(expected, actual, rtol, atol, path) -> list:
    """A table cell whose numbers are compared with ``rtol`` (e.g. '6 (+410)' vs '6 (+367)'):
    the same text around them and the same count of numbers, each within the tolerance."""
    e, a = str(expected), str(actual)
    if _NUMBER.sub("#", e) != _NUMBER.sub("#", a):
        return [f"{path}: expected {expected!r}, got {actual!r}"]
    for x, y in zip(_NUMBER.findall(e), _NUMBER.findall(a)):
        if not math.isclose(float(x), float(y), rel_tol=rtol, abs_tol=atol):
            return [f"{path}: expected {expected!r}, got {actual!r} (rtol {rtol:g})"]
    return []


def compare_rows(expected, actual, rtol, atol, column_rtol=None, ignore=(),
                 row_rtol=None) -> list:
    """Differences between two tables (lists of rows). A row that holds a column name of
    ``column_rtol`` is a header: below it, the cells of that column are compared with that
    column's relative tolerance (numbers inside the text too), the others as in
    :func:`compare_values`. A row that holds a cell named in ``row_rtol`` (a key-value table,
    e.g. the macros' ``iterations`` rows) has all its cells compared with that tolerance."""
    column_rtol, row_rtol = column_rtol or {}, row_rtol or {}
    if len(expected) != len(actual):
        return [f": expected {len(expected)} entries, got {len(actual)}"]
    out, header = [], []
    for i, (er, ar) in enumerate(zip(expected, actual)):
        if isinstance(er, list) and any(c in column_rtol for c in er):
            header = er
        if not (isinstance(er, list) and isinstance(ar, list)) or len(er) != len(ar):
            out += compare_values(er, ar, rtol, atol, f"[{i}]", ignore)
            continue
        row_tol = next((float(row_rtol[c]) for c in er if c in row_rtol), None)
        if row_tol is not None:
            for j, (e, a) in enumerate(zip(er, ar)):
                out += compare_cell_numbers(e, a, row_tol, atol, f"[{i}][{j}]")
            continue
        for j, (e, a) in enumerate(zip(er, ar)):
            name = header[j] if j < len(header) and er is not header else None
            if name in column_rtol:
                out += compare_cell_numbers(e, a, float(column_rtol[name]), atol, f"[{i}][{j}]")
            else:
                out += compare_values(e, a, rtol, atol, f"[{i}][{j}]", ignore)
    return out


def load_numbers(path: Path):
    """A sidecar JSON or a table CSV (list of rows)."""
    if path.suffix == ".json":
        return json.loads(path.read_text())
    from wbto.analysis.sidecar import read_csv
    return read_csv(path)


def number_files(work: Path) -> list:
    """Relative paths of the sidecars and table CSVs of a build."""
    files = sorted((work / "figures").rglob("*.json")) + sorted(
        p for p in (work / "thesis" / "generated").rglob("*.csv")
        if "timings" not in p.relative_to(work).parts)
    return [p.relative_to(work) for p in files]


def check_numbers(work: Path, expected_dir: Path, cfg: dict, skip_robots=()) -> list:
    """Failures of the sidecars/CSVs of ``work`` against ``expected_dir``."""
    failures = []
    built = set(number_files(work))
    wanted = {p.relative_to(expected_dir) for p in expected_dir.rglob("*")
              if p.is_file() and p.suffix in (".json", ".csv")}
    for rel in sorted(built | wanted):
        if any(r in rel.parts for r in skip_robots):
            continue
        if rel not in built:
            failures.append(f"{rel}: expected (tests/expected/{rel}) but not built")
            continue
        if rel not in wanted:
            failures.append(f"{rel}: no expected values (run workflow/ci/check.sh --update)")
            continue
        expected, actual = load_numbers(expected_dir / rel), load_numbers(work / rel)
        rtol, atol = cfg.get("rtol", 1e-2), cfg.get("atol", 1e-6)
        ignore = tuple(cfg.get("ignore_keys") or ())
        if rel.suffix == ".csv":
            diffs = compare_rows(expected, actual, rtol, atol, cfg.get("column_rtol"), ignore,
                                 cfg.get("row_rtol"))
        else:
            diffs = compare_values(expected, actual, rtol, atol, ignore=ignore,
                                   key_atol=cfg.get("key_atol"))
        failures += [f"{rel}: {d}" for d in diffs[:10]]
        if len(diffs) > 10:
            failures.append(f"{rel}: ... {len(diffs) - 10} more differences")
    return failures


# --- 3. images --------------------------------------------------------------------------------

def render_png(pdf: Path, png: Path, dpi: int) -> Path:
    """First page of ``pdf`` as ``png`` (pdftoppm, anti-aliased, fixed dpi)."""
    png.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(["pdftoppm", "-png", "-r", str(dpi), "-singlefile", str(pdf),
                    str(png.with_suffix(""))], check=True)
    return png


def compare_png(baseline: Path, actual: Path, tol: float) -> str | None:
    """None when ``actual`` matches ``baseline`` within the RMS ``tol``, else the failure text
    (matplotlib writes ``{actual}-failed-diff.png`` next to ``actual``)."""
    from matplotlib.testing.compare import compare_images
    if not baseline.exists():
        return f"no baseline {baseline} (run workflow/ci/check.sh --update)"
    from matplotlib.testing.exceptions import ImageComparisonFailure
    try:
        result = compare_images(str(baseline), str(actual), tol, in_decorator=True)
    except ImageComparisonFailure as error:  # different sizes: compare both padded with white
        from PIL import Image
        a, b = Image.open(baseline).convert("RGB"), Image.open(actual).convert("RGB")
        size = (max(a.width, b.width), max(a.height, b.height))
        padded = []
        for image, path in ((a, actual.with_name(actual.stem + "-baseline-padded.png")),
                            (b, actual.with_name(actual.stem + "-padded.png"))):
            canvas = Image.new("RGB", size, "white")
            canvas.paste(image, (0, 0))
            canvas.save(path)
            padded.append(path)
        result = compare_images(str(padded[0]), str(padded[1]), tol, in_decorator=True)
        sizes = f"size {b.width}x{b.height} instead of {a.width}x{a.height}"
        if result is None:
            return f"{sizes} ({error})"
        return (f"{sizes}; RMS {result['rms']:.2f} > {tol} after padding (baseline {baseline}, "
                f"got {actual}, diff {result.get('diff')})")
    if result is None:
        return None
    diff = result.get("diff")
    return (f"RMS {result['rms']:.2f} > {tol} (baseline {baseline}, got {actual}"
            + (f", diff {diff})" if diff else ")"))


def check_images(work: Path, out: Path, baseline_dir: Path, cfg: dict, skip_robots=(),
                 update=False) -> list:
    failures = []
    for rel in cfg.get("baselines") or []:
        rel = Path(rel)
        if any(r in rel.parts for r in skip_robots):
            continue
        pdf = work / "figures" / rel
        if not pdf.exists():
            failures.append(f"figures/{rel}: not built")
            continue
        png = render_png(pdf, out / rel.with_suffix(".png"), int(cfg.get("dpi", 40)))
        baseline = baseline_dir / rel.with_suffix(".png")
        if update:
            baseline.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(png, baseline)
            continue
        problem = compare_png(baseline, png, float(cfg.get("tol", 3.0)))
        if problem:
            failures.append(f"figures/{rel}: {problem}")
    return failures


# --- 1. plans ---------------------------------------------------------------------------------

def check_plan(rel: str, meta: dict, cfg: dict) -> list:
    """Failures of one solution JSON against the ``plans`` limits of check.yaml."""
    out = []
    status = meta.get("status")
    if status not in cfg.get("status", ["converged"]):
        out.append(f"{rel}: status {status}")
    if cfg.get("task_achieved_required", True) and meta.get("task_achieved") is False:
        out.append(f"{rel}: task not achieved ({meta.get('task_errors')})")
    solver = meta.get("solver") or Path(rel).stem
    limits = (cfg.get("max_violation") or {}).get(solver, {})
    for kind, value in (meta.get("max_violation") or {}).items():
        limit = limits.get(kind)
        if value is None or not math.isfinite(float(value)):
            out.append(f"{rel}: max_violation.{kind} = {value}")
        elif limit is not None and float(value) > float(limit):
            out.append(f"{rel}: max_violation.{kind} = {float(value):.3g} > {limit}")
    if cfg.get("physics_check_passed", True):
        if not (meta.get("physics_check") or {}).get("passed"):
            out.append(f"{rel}: physics_check.passed is not true")
    td = cfg.get("touchdown") or {}
    feet = [ft for t in meta.get("touchdown") or [] for ft in (t.get("feet") or {}).values()]
    if meta.get("touchdown") is None:
        out.append(f"{rel}: no touchdown report")
    for ft in feet:
        if "max_height_m" in td and abs(ft["height_m"]) > td["max_height_m"]:
            out.append(f"{rel}: touchdown sole height {ft['height_m']:.3g} m")
        if ("max_placement_error_m" in td
                and ft["placement_error_m"] > td["max_placement_error_m"]):
            out.append(f"{rel}: touchdown placement error {ft['placement_error_m']:.3g} m")
    out += check_executability(rel, meta, cfg.get("executability"))
    final = meta.get("final_state")
    if final is None:
        out.append(f"{rel}: no final_state report")
    elif (cfg.get("final_state") or {}).get("max_abs_velocity") is not None:
        limit = cfg["final_state"]["max_abs_velocity"]
        if not final.get("max_abs_velocity", math.inf) <= limit:
            out.append(f"{rel}: final max |v| {final.get('max_abs_velocity')} > {limit}")
    return out


def check_executability(rel: str, meta: dict, cfg: dict | None) -> list:
    """Failures of a solution JSON's ``executability`` report (wbto.analysis.admissibility)
    against check.yaml ``plans.executability``: for a plan of the default formulation
    (``formulation: executable``) every condition named in ``required`` must hold (e.g.
    ``sole_sink``: the soles sink at most 0.5 mm where they landed); a plan of the thesis's
    formulation (``formulation: thesis``) must fail every condition in ``thesis_fails`` (the
    check sees what it is meant to see)."""
    if not cfg:
        return []
    report = meta.get("executability")
    if report is None:
        return [f"{rel}: no executability report"]
    out = []
    if meta.get("formulation") == "thesis":
        for name in cfg.get("thesis_fails") or []:
            check = (report.get("checks") or {}).get(name)
            if check is None or check.get("ok"):
                out.append(f"{rel}: a plan of the thesis's formulation passes '{name}' (expected "
                           f"to fail it: value {None if check is None else check['value']})")
        return out
    for name in cfg.get("required") or []:
        check = (report.get("checks") or {}).get(name)
        if check is None:
            out.append(f"{rel}: executability has no condition '{name}'")
        elif not check.get("ok"):
            where = ", ".join(f"{k} {check[k]}" for k in ("foot", "joint", "knot")
                              if k in check)
            out.append(f"{rel}: not executable: {name} {check['value']:.3g} {check['unit']} "
                       f"({where}; limit {check['limit']:.3g})")
    return out


def check_plans(work: Path, cfg: dict, skip_robots=()) -> tuple:
    failures, seen = [], []
    for path in sorted((work / "data" / "solutions").glob("*/*/*.json")):
        rel = str(path.relative_to(work))
        if any(r in path.parts for r in skip_robots):
            continue
        seen.append(rel)
        failures += check_plan(rel, json.loads(path.read_text()), cfg)
    if not seen:
        failures.append("no solution JSON under data/solutions/")
    return failures, seen


# --- 4. thesis --------------------------------------------------------------------------------

def unwrap_log(text: str) -> str:
    """Join TeX's 79-character log line wraps."""
    out, continued = [], False
    for line in text.split("\n"):
        if continued:
            out[-1] += line
        else:
            out.append(line)
        continued = len(line) == 79
    return "\n".join(out)


def thesis_report(log_text: str) -> dict:
    text = unwrap_log(log_text)
    return {
        "undefined_references": sorted(set(re.findall(
            r"(?:Reference|Citation) `([^']+)' on page \S+ undefined", text))),
        "rerun_undefined": "There were undefined references" in text,
        "missing_files": sorted(set(re.findall(r"File `([^']+)' not found", text))),
        "skipped": sorted(set(re.findall(r"wbto: (?:figure|table) (\S+) was not built", text))),
        "overfull": len(re.findall(r"^Overfull \\[hv]box", text, flags=re.M)),
        "underfull": len(re.findall(r"^Underfull \\[hv]box", text, flags=re.M)),
    }


def check_thesis(log_text: str, cfg: dict, with_rh5: bool, label: str) -> tuple:
    report = thesis_report(log_text)
    allowed = list(cfg.get("allowed_missing") or [])
    if not with_rh5:
        allowed += list(cfg.get("allowed_missing_without_rh5") or [])
    out = []
    if report["undefined_references"] or report["rerun_undefined"]:
        out.append(f"thesis ({label}): undefined references {report['undefined_references']}")
    if report["missing_files"]:
        out.append(f"thesis ({label}): missing files {report['missing_files']}")
    missing = [p for p in report["skipped"] if not any(fnmatch.fnmatch(p, a) for a in allowed)]
    if missing:
        out.append(f"thesis ({label}): figures/tables not built: {missing}")
    budget = int(cfg.get("overfull_budget", 0))
    if report["overfull"] > budget:
        out.append(f"thesis ({label}): {report['overfull']} overfull boxes > budget {budget}")
    return out, report


# --- build ------------------------------------------------------------------------------------

def project_files(root: Path) -> list:
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=root, check=True, capture_output=True).stdout.decode()
    return [f for f in listed.split("\0") if f and not f.startswith(("build/", ".ci"))]


def sync(root: Path, work: Path) -> None:
    """Copy the project's files into ``work`` (only those that changed: mtimes are kept, so
    Snakemake reruns only what a change touches)."""
    for rel in project_files(root):
        src, dst = root / rel, work / rel
        if not src.is_file():
            continue
        if dst.exists():
            a, b = src.stat(), dst.stat()
            if a.st_size == b.st_size and int(a.st_mtime) == int(b.st_mtime):
                continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def rh5_dir(root: Path) -> str | None:
    env = os.environ.get("WBTO_RH5_DIR")
    if env:
        return env if Path(env).is_dir() else None
    default = root.parent / "shared" / "robots" / "rh5"
    return str(default.resolve()) if default.is_dir() else None


def snakemake(work: Path, rh5: str, cores: int, log: Path) -> float:
    env = dict(os.environ, WBTO_RH5_DIR=rh5, OPENBLAS_NUM_THREADS="1",
               PYTHONPATH=str(work / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    exe = Path(sys.executable).with_name("snakemake")
    cmd = [str(exe if exe.exists() else "snakemake"), "--cores", str(cores), "--configfile",
           PROFILE, "--rerun-incomplete", "all"]
    start = time.monotonic()
    with open(log, "w") as f:
        rc = subprocess.run(cmd, cwd=work, env=env, stdout=f, stderr=subprocess.STDOUT).returncode
    elapsed = time.monotonic() - start
    if rc:
        tail = "\n".join(log.read_text().splitlines()[-25:])
        raise SystemExit(f"wbto check: the CI build failed (see {log}):\n{tail}")
    return elapsed


def check_report(work: Path, rh5: str, cores: int, out: Path) -> tuple:
    """`make report` on the CI build: the report pages, then snakemake --report. Every figure
    PDF of the build, every table page, the run-time and provenance pages and the thesis PDF
    must be in it. Returns (failures, summary)."""
    env = dict(os.environ, WBTO_RH5_DIR=rh5, OPENBLAS_NUM_THREADS="1",
               PYTHONPATH=str(work / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    exe = Path(sys.executable).with_name("snakemake")
    base = [str(exe if exe.exists() else "snakemake"), "--configfile", PROFILE]
    html = out / "report.html"
    log = out / "report.log"
    with open(log, "w") as f:
        for cmd in (base + ["--cores", str(cores), "--rerun-incomplete", "report_assets"],
                    base + ["--cores", "1", "--report", str(html), "report_assets"]):
            if subprocess.run(cmd, cwd=work, env=env, stdout=f, stderr=subprocess.STDOUT).returncode:
                return [f"report: `{' '.join(cmd[1:])}` failed (see {log})"], {}
    added = re.findall(r"^Adding (\S+) \(", log.read_text(), flags=re.M)
    expected = ([p.name for p in (work / "figures").rglob("*.pdf")]
                + [p.name for p in (work / "report" / "tables").rglob("*.html")]
                + ["runtimes.html", "provenance.html"]
                + (["thesis.pdf"] if shutil.which("latexmk") else []))
    missing = sorted(set(expected) - set(added))
    counts = {"added": len(added), "expected": len(expected), "bytes": html.stat().st_size}
    failures = []
    if missing or len(added) != len(expected):
        failures.append(f"report: {len(added)} items in {html}, {len(expected)} expected; "
                        f"missing {missing[:10]}")
    return failures, counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--update", action="store_true",
                    help="rewrite tests/expected/ and tests/baselines/ from this build")
    ap.add_argument("--fresh", action="store_true", help="delete build/ci/ first")
    ap.add_argument("--no-build", action="store_true", help="check what build/ci/ holds")
    ap.add_argument("--dir", default=str(ROOT / "build" / "ci"), help="CI build folder")
    ap.add_argument("--cores", type=int, default=2)
    args = ap.parse_args(argv)

    cfg = yaml.safe_load(CHECK_CFG.read_text())
    out = Path(args.dir).resolve()
    work = out / "work"
    if args.fresh and out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    rh5 = rh5_dir(ROOT)
    failures, report = [], {"profile": PROFILE, "rh5": rh5, "timings_s": {}}
    start = time.monotonic()
    log_no_rh5 = out / "thesis-without-rh5.log"
    if not args.no_build:
        sync(ROOT, work)
        # 1st build: without RH5 (its figures removed, so the thesis cannot include them)
        for d in (work / "figures").glob("chapter*/rh5"):
            shutil.rmtree(d)
        report["timings_s"]["build_without_rh5"] = round(
            snakemake(work, NO_RH5, args.cores, out / "snakemake-without-rh5.log"), 1)
        shutil.copyfile(work / "thesis" / "build" / "thesis.log", log_no_rh5)
        if rh5:
            report["timings_s"]["build_with_rh5"] = round(
                snakemake(work, rh5, args.cores, out / "snakemake-with-rh5.log"), 1)
        else:
            print("wbto check: RH5 is not on this machine (WBTO_RH5_DIR, ../shared/robots/rh5):"
                  " its plans, numbers and images are not checked", file=sys.stderr)
    skip = () if rh5 else ("rh5",)
    if not args.no_build:
        start_report = time.monotonic()
        report_failures, report["report"] = check_report(work, rh5 or NO_RH5, args.cores, out)
        failures += report_failures
        report["timings_s"]["report"] = round(time.monotonic() - start_report, 1)

    sys.path.insert(0, str(work / "src"))
    plan_failures, plans = check_plans(work, cfg.get("plans") or {}, skip)
    failures += plan_failures
    report["plans"] = plans
    if args.update:
        if EXPECTED.exists():
            for p in EXPECTED.rglob("*"):
                if p.is_file() and not any(r in p.parts for r in skip):
                    p.unlink()
        for rel in number_files(work):
            (EXPECTED / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(work / rel, EXPECTED / rel)
        check_images(work, out / "png", BASELINES, cfg.get("images") or {}, skip, update=True)
        print(f"wbto check: wrote {len(number_files(work))} expected files to {EXPECTED} and the "
              f"baseline images to {BASELINES}")
    else:
        failures += check_numbers(work, EXPECTED, cfg.get("numbers") or {}, skip)
        failures += check_images(work, out / "png", BASELINES, cfg.get("images") or {}, skip)
    report["thesis"] = {}
    for label, log, with_rh5 in (("without RH5", log_no_rh5, False),
                                 ("with RH5", work / "thesis" / "build" / "thesis.log", True)):
        if with_rh5 and not rh5:
            continue
        if not log.exists():
            failures.append(f"thesis ({label}): no log {log}")
            continue
        thesis_failures, rep = check_thesis(log.read_text(errors="replace"),
                                            cfg.get("thesis") or {}, with_rh5, label)
        failures += thesis_failures
        report["thesis"][label] = rep
    report["timings_s"]["total"] = round(time.monotonic() - start, 1)
    report["failures"] = failures
    (out / "report.json").write_text(json.dumps(report, indent=1) + "\n")
    for label, rep in report["thesis"].items():
        print(f"wbto check: thesis {label}: {len(rep['undefined_references'])} undefined "
              f"references, {len(rep['missing_files'])} missing files, {rep['overfull']} overfull"
              f" / {rep['underfull']} underfull boxes, {len(rep['skipped'])} allowed skips")
    print(f"wbto check: {len(plans)} plans, {len(number_files(work))} sidecars/CSVs, "
          f"{len((cfg.get('images') or {}).get('baselines') or [])} baseline images; "
          f"{report['timings_s']}")
    if failures:
        print(f"wbto check: FAILED ({len(failures)}):", *failures, sep="\n  ", file=sys.stderr)
        return 1
    print("wbto check: passed" + (" (expected values and baselines updated)" if args.update
                                  else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
