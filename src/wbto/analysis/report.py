"""Pages of the HTML report (``make report``): tables as HTML, run times from the benchmark
files, and the provenance of the build.

Everything here reads saved files only: the tables' CSVs, Snakemake's benchmark TSVs
(``logs/benchmarks/**.tsv``, one per job: wall seconds ``s``, peak memory ``max_rss`` in MB),
the configs and the solution JSONs. The run-time and provenance pages describe one build (its
machine, its times, its git revision), so unlike the results they are not byte-identical
between builds.
"""
from __future__ import annotations

import csv
import hashlib
import html
import importlib.metadata
import json
import platform
import re
from pathlib import Path

import pandas as pd

from ..provenance import PACKAGES, git_revision

# what the report lists besides the runtime packages of wbto.provenance
REPORT_PACKAGES = (*PACKAGES, "snakemake", "pandas", "matplotlib", "imageio-ffmpeg")

STYLE = ("body{font-family:sans-serif;font-size:13px;margin:1em}"
         "table{border-collapse:collapse}th,td{border:1px solid #bbb;padding:2px 6px;"
         "text-align:right}th{background:#eee}td:first-child,th:first-child{text-align:left}")


def page(title: str, sections) -> str:
    """A small standalone HTML page: ``sections`` = [(heading, DataFrame or text)]."""
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
             f"</title><style>{STYLE}</style></head><body><h2>{html.escape(title)}</h2>"]
    for heading, body in sections:
        parts.append(f"<h3>{html.escape(heading)}</h3>")
        if isinstance(body, pd.DataFrame):
            parts.append(body.to_html(index=False, na_rep="", border=0, escape=True))
        else:
            parts.append(f"<p>{html.escape(str(body))}</p>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def read_rows(csv_path) -> pd.DataFrame:
    """A thesis CSV as text cells. Some hold several blocks with different column counts (the
    first field names the block), so rows are padded to the widest one; the first row is the
    header, extra columns are unnamed."""
    with open(csv_path, newline="") as handle:
        rows = list(csv.reader(handle))
    if not rows:
        return pd.DataFrame()
    width = max(len(row) for row in rows)
    header = rows[0] + [f"({i + 1})" for i in range(len(rows[0]), width)]
    body = [row + [""] * (width - len(row)) for row in rows[1:]]
    return pd.DataFrame(body, columns=header)


def table_page(csv_path, title: str) -> str:
    """The table of a thesis CSV as an HTML page (the same rows as its LaTeX table)."""
    frame = read_rows(csv_path)
    return page(title, [(f"{Path(csv_path).name} ({len(frame)} rows)", frame)])


def rule_of(rel: str, rules: dict) -> str:
    """The rule whose benchmark pattern (``rules``: {rule: regex of ``logs/benchmarks/...``})
    matches ``rel`` (relative to ``logs/benchmarks``); the most specific one (the longest
    pattern) when several do; else the first folder of ``rel`` in brackets."""
    path = "logs/benchmarks/" + rel
    matches = [(len(regex), name) for name, regex in rules.items() if re.match(regex, path)]
    return max(matches)[1] if matches else f"({rel.split('/', 1)[0]})"


def benchmarks(root, rules: dict | None = None) -> pd.DataFrame:
    """One row per benchmark file below ``root`` (``logs/benchmarks``): its ``rule`` (by the
    rules' benchmark patterns, :func:`rule_of`; without ``rules`` the first folder: generate,
    solve, figures, ...), ``job`` (the path below ``root``), wall seconds ``s`` and
    ``max_rss_mb`` (the last line of each TSV: the last attempt)."""
    root = Path(root)
    rows = []
    for path in sorted(root.rglob("*.tsv")):
        table = pd.read_csv(path, sep="\t")
        if table.empty or "s" not in table:
            continue
        last = table.iloc[-1]
        rel = path.relative_to(root).as_posix()
        rss = pd.to_numeric(last.get("max_rss"), errors="coerce")
        rule = rule_of(rel, rules) if rules else rel.split("/", 1)[0]
        rows.append({"rule": rule, "job": rel[:-len(".tsv")], "s": float(last["s"]),
                     "max_rss_mb": float(rss)})
    return pd.DataFrame(rows, columns=["rule", "job", "s", "max_rss_mb"])


def runtime_summary(jobs: pd.DataFrame) -> pd.DataFrame:
    """Per rule: jobs, total / median / max wall seconds, max peak memory (MB); slowest
    first."""
    if jobs.empty:
        return pd.DataFrame(columns=["rule", "jobs", "total_s", "median_s", "max_s",
                                     "max_rss_mb"])
    grouped = jobs.groupby("rule", sort=True)
    summary = pd.DataFrame({
        "jobs": grouped.size(),
        "total_s": grouped["s"].sum().round(1),
        "median_s": grouped["s"].median().round(2),
        "max_s": grouped["s"].max().round(1),
        "max_rss_mb": grouped["max_rss_mb"].max().round(0),
    }).reset_index()
    return summary.sort_values("total_s", ascending=False, kind="stable")


def runtimes_page(root, rules: dict | None = None) -> str:
    """The run-time page: the per-rule summary, then every job, slowest first."""
    jobs = benchmarks(root, rules)
    detail = jobs.assign(s=jobs["s"].round(2), max_rss_mb=jobs["max_rss_mb"].round(0))
    detail = detail.sort_values("s", ascending=False, kind="stable")
    total = f"{len(jobs)} jobs, {jobs['s'].sum():.0f} s of job time in all" if len(jobs) \
        else "no benchmark files yet"
    return page("Run times per rule (Snakemake benchmark files)", [
        ("Summary", total), ("Per rule", runtime_summary(jobs)), ("Per job", detail)])


def file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def versions() -> pd.DataFrame:
    rows = [{"package": "python", "version": platform.python_version()}]
    for name in REPORT_PACKAGES:
        try:
            version = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            version = "not installed"
        rows.append({"package": name, "version": version})
    return pd.DataFrame(rows)


def config_hashes(config_dir) -> pd.DataFrame:
    """SHA-256 of every config file (the bytes as committed)."""
    config_dir = Path(config_dir)
    rows = [{"config": str(p.relative_to(config_dir.parent)), "sha256": file_sha256(p)}
            for p in sorted(config_dir.rglob("*.yaml"))]
    return pd.DataFrame(rows, columns=["config", "sha256"])


def solution_provenance(solutions_dir) -> pd.DataFrame:
    """Per saved solution: robot, experiment, solver, status, the config hash and git revision
    it was built with (from its JSON)."""
    rows = []
    for path in sorted(Path(solutions_dir).glob("*/*/*.json")):
        if path.name.endswith(".failed.json"):
            continue
        meta = json.loads(path.read_text())
        rows.append({"robot": path.parts[-3], "experiment": path.parts[-2],
                     "solver": path.stem, "status": meta.get("status"),
                     "task_achieved": meta.get("task_achieved"),
                     "config_sha256": str(meta.get("config_sha256", ""))[:16],
                     "git_revision": meta.get("git_revision")})
    return pd.DataFrame(rows, columns=["robot", "experiment", "solver", "status",
                                       "task_achieved", "config_sha256", "git_revision"])


def provenance_page(project_root, solutions_dir) -> str:
    """The provenance page: git revision, package versions, config hashes, per solution."""
    root = Path(project_root)
    return page("Provenance of this build", [
        ("Git revision", git_revision(root)),
        ("Package versions", versions()),
        ("Config files (SHA-256 of the bytes)", config_hashes(root / "configs")),
        ("Solutions (config hash: first 16 hex digits of the solution's config_sha256)",
         solution_provenance(solutions_dir)),
    ])
