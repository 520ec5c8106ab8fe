"""Size the cluster resources of the rules from their benchmark files (README "On a cluster").

    .venv/bin/python workflow/tools/size_resources.py build/ci/work          # the CI build
    .venv/bin/python workflow/tools/size_resources.py . build/ci/work        # several builds
    .venv/bin/python workflow/tools/size_resources.py --no-documented .      # measured only
    .venv/bin/python workflow/tools/size_resources.py --yaml build/ci/work   # set-resources YAML

Every rule writes ``logs/benchmarks/{stage}/....tsv`` (Snakemake's ``benchmark:``: columns
``s``, ``h:m:s``, ``max_rss`` (MB), ...). Each TSV found under the given roots (a project
folder, i.e. ``{root}/logs/benchmarks``, or a benchmarks folder itself) is assigned to its rule
by the rule's ``benchmark:`` pattern, read from ``Snakefile`` and ``workflow/rules/*.smk``.
Per rule it prints the number of benchmark files, the largest run time and peak RSS, and a
suggestion: ``runtime`` (minutes) = ``--factor`` x the largest run time, rounded up to the next
of 5, 10, 15, 20, 30, 45 min, 1, 1.5, 2, 3, 4, 6, 8, 12, 24 h; ``mem_mb`` = ``--factor`` x the
peak RSS rounded up to a multiple of 500 MB (at least 500). The last column shows what the rule
declares (``resources:`` in the .smk; ``-`` = the profile's ``default-resources``).

Runs that a small build does not contain (the sweep, the long motions, the videos) are taken
from the measurements documented in README.md / docs/ (``DOCUMENTED`` below, with their
source; ``--no-documented`` leaves them out). A measured value only replaces a documented one
when it is larger.
"""
from __future__ import annotations

import argparse
import csv
import math
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# Largest run times (s) / peak RSS (MB) of runs the CI profile does not build: documented in
# README.md / docs/, or measured once in a copy of the project (2026-12-18, this 2-core machine,
# git 6a5100c; `snakemake --cores 1` with robots [talos], experiments [balance_one_leg],
# controllers [wbc], sweeps and push_study null): the 970-knot balancing is the longest plan.
# (rule: (seconds, rss_mb or None, where it comes from))
DOCUMENTED = {
    "solve": (2284.0, 4000.0,
              "docs/sweeps.md 'End to end': constrained solve of the Talos obstacle sweep "
              "point, 2284 s (points beyond the boundary 8-25 min); peak RSS: Talos "
              "balance_one_leg in mode constrained, 4000 MB in 337 s (penalty 1447 MB, 28 s)"),
    "push_study": (360.0, None,
                   "docs/validation.md 'make chapter6 end to end': wbc on the balancing "
                   "4.5-6 min"),
    "sweep_boundary": (6000.0, None,
                       "docs/sweeps.md: up to 4 bisection solves (0.01 m tolerance in a 0.15 m "
                       "grid interval) x 25 min, the slowest undecided point (measured: RH5 "
                       "vertical boundary 31 min for two solves, README)"),
    "video": (1460.0, None,
              "docs/validation.md 'Videos': a balancing video, about 900 frames x 1.62 s per "
              "frame (the slowest measured rate; median 0.73)"),
    "simulate": (28.0, 366.0,
                 "Talos balance_one_leg (29 s of motion) with wbc: 28 s, 366 MB"),
}

LADDER_MIN = [5, 10, 15, 20, 30, 45, 60, 90, 120, 180, 240, 360, 480, 720, 1440]


def suggest_runtime(seconds: float, factor: float) -> int:
    """Minutes: factor x seconds, rounded up to the next step of LADDER_MIN."""
    minutes = factor * seconds / 60.0
    for step in LADDER_MIN:
        if minutes <= step:
            return step
    return int(math.ceil(minutes / 1440.0) * 1440)


def suggest_mem(rss_mb: float, factor: float) -> int:
    """MB: factor x peak RSS, rounded up to a multiple of 500 (at least 500)."""
    return max(500, int(math.ceil(factor * rss_mb / 500.0)) * 500)


# --- the rules and their benchmark patterns ---------------------------------------------------

def workflow_files(root: Path = ROOT) -> list:
    return [root / "Snakefile", *sorted((root / "workflow" / "rules").glob("*.smk"))]


def parse_rules(files) -> dict:
    """{rule: {"benchmark": pattern | None, "resources": {name: text}, "threads": text | None,
    "file": path}} from the Snakefile and .smk texts (indentation-based: a rule's block is the
    lines indented below ``rule name:``; ``resources:`` lists ``name=value`` lines)."""
    rules = {}
    for path in files:
        lines = Path(path).read_text().splitlines()
        current = None
        section = None
        for line in lines:
            m = re.match(r"^(?:rule|checkpoint)\s+(\w+)\s*:", line)
            if m:
                current = rules.setdefault(m.group(1), {"benchmark": None, "resources": {},
                                                        "threads": None, "file": str(path)})
                section = None
                continue
            if current is None:
                continue
            if line.strip() and not line.startswith((" ", "\t")):
                current, section = None, None  # dedent: the rule's block ended
                continue
            m = re.match(r"^    (\w+):\s*(.*)$", line)
            if m:
                section, rest = m.group(1), m.group(2).split("#")[0].strip()
                if section == "threads" and rest:
                    current["threads"] = rest
                if section == "benchmark" and rest:
                    current["benchmark"] = rest.strip("\"'")
                if section == "resources" and rest:
                    for item in rest.split(","):
                        if "=" in item:
                            k, v = item.split("=", 1)
                            current["resources"][k.strip()] = v.strip()
                continue
            text = line.split("#")[0].strip() if section == "resources" else line.strip()
            if section == "benchmark" and current["benchmark"] is None and text:
                current["benchmark"] = text.rstrip(",").strip("\"'")
            elif section == "resources" and "=" in text:
                k, v = text.rstrip(",").split("=", 1)
                current["resources"][k.strip()] = v.strip().split("#")[0].strip()
    return rules


def pattern_regex(pattern: str) -> tuple:
    """(compiled regex of a benchmark pattern relative to logs/benchmarks/, literal length)."""
    rel = pattern.split("logs/benchmarks/", 1)[-1]
    parts = re.split(r"(\{[^}]+\})", rel)
    out, literal = "", 0
    for part in parts:
        if part.startswith("{") and part.endswith("}"):
            name = part[1:-1].split(",")[0].strip()
            # the suffix wildcard is empty or _penalty / _constrained (Snakefile constraints)
            out += "(?:_penalty|_constrained)?" if name == "suffix" else "[^/]+"
        else:
            out += re.escape(part)
            literal += len(part)
    return re.compile(out + r"\Z"), literal


def rule_of(rel: str, patterns: list) -> str | None:
    """The rule whose pattern matches ``rel`` (relative to logs/benchmarks/); the one with the
    most literal characters when several do (generate_point before generate)."""
    best, best_literal = None, -1
    for name, regex, literal in patterns:
        if regex.match(rel) and literal > best_literal:
            best, best_literal = name, literal
    return best


# --- the benchmark files ----------------------------------------------------------------------

def benchmark_dirs(roots) -> list:
    dirs = []
    for root in roots:
        root = Path(root)
        if (root / "logs" / "benchmarks").is_dir():
            dirs.append(root / "logs" / "benchmarks")
        elif root.is_dir():
            dirs.append(root)
        else:
            raise SystemExit(f"size_resources: no such folder: {root}")
    return dirs


def read_tsv(path: Path) -> list:
    """[(seconds, max_rss_mb)] of one benchmark file (one row per repeat; 'NA' skipped)."""
    rows = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f, delimiter="\t"):
            try:
                s = float(row["s"])
            except (KeyError, TypeError, ValueError):
                continue
            try:
                rss = float(row.get("max_rss"))
            except (TypeError, ValueError):
                rss = float("nan")
            rows.append((s, rss))
    return rows


def collect(roots, rules: dict) -> tuple:
    """({rule: {"jobs", "max_s", "max_rss_mb", "slowest"}}, [unassigned relative paths])."""
    patterns = [(name, *pattern_regex(r["benchmark"])) for name, r in rules.items()
                if r["benchmark"]]
    stats, unassigned = {}, []
    for bdir in benchmark_dirs(roots):
        for path in sorted(bdir.rglob("*.tsv")):
            rel = path.relative_to(bdir).as_posix()
            name = rule_of(rel, patterns)
            if name is None:
                unassigned.append(rel)
                continue
            st = stats.setdefault(name, {"jobs": 0, "max_s": 0.0, "max_rss_mb": 0.0,
                                         "slowest": None})
            for s, rss in read_tsv(path):
                st["jobs"] += 1
                if s >= st["max_s"]:
                    st["max_s"], st["slowest"] = s, rel
                if not math.isnan(rss):
                    st["max_rss_mb"] = max(st["max_rss_mb"], rss)
    return stats, unassigned


def table(stats: dict, rules: dict, factor: float, documented: bool) -> list:
    """Rows: rule, jobs, max_s, max_rss_mb, source, runtime, mem_mb, declared."""
    rows = []
    names = sorted(set(stats) | (set(DOCUMENTED) if documented else set()))
    for name in names:
        st = stats.get(name, {"jobs": 0, "max_s": 0.0, "max_rss_mb": 0.0, "slowest": None})
        max_s, rss, source = st["max_s"], st["max_rss_mb"], "measured"
        if documented and name in DOCUMENTED:
            doc_s, doc_rss, _ = DOCUMENTED[name]
            if doc_s > max_s:
                max_s, source = doc_s, "documented"
            if doc_rss and doc_rss > rss:
                rss = doc_rss
        declared = rules.get(name, {}).get("resources", {})
        decl = ("runtime={}, mem_mb={}".format(declared.get("runtime", "-"),
                                               declared.get("mem_mb", "-"))
                if declared else "-")
        rows.append({"rule": name, "jobs": st["jobs"], "max_s": round(max_s, 2),
                     "max_rss_mb": round(rss, 1), "source": source,
                     "runtime": suggest_runtime(max_s, factor),
                     "mem_mb": suggest_mem(rss, factor) if rss else None,
                     "declared": decl})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("roots", nargs="+", help="project folders (their logs/benchmarks/) or "
                    "benchmark folders")
    ap.add_argument("--factor", type=float, default=2.0, help="margin over the largest run "
                    "(default 2)")
    ap.add_argument("--no-documented", action="store_true",
                    help="only what the benchmark files hold")
    ap.add_argument("--yaml", action="store_true",
                    help="print the suggestion as a profile's set-resources mapping")
    ap.add_argument("--project", default=str(ROOT), help="where Snakefile and workflow/ are")
    args = ap.parse_args(argv)

    rules = parse_rules(workflow_files(Path(args.project)))
    stats, unassigned = collect(args.roots, rules)
    if not stats:
        print("size_resources: no benchmark files found under " + ", ".join(args.roots),
              file=sys.stderr)
        return 1
    rows = table(stats, rules, args.factor, not args.no_documented)
    if args.yaml:
        print("set-resources:")
        for r in rows:
            mem = f", mem_mb: {r['mem_mb']}" if r["mem_mb"] else ""
            print(f"  {r['rule']}: {{runtime: {r['runtime']}{mem}}}")
        return 0
    head = ["rule", "jobs", "max_s", "max_rss_mb", "source", "runtime", "mem_mb", "declared"]
    out = [head] + [[str(r[h]) if r[h] is not None else "-" for h in head] for r in rows]
    widths = [max(len(row[i]) for row in out) for i in range(len(head))]
    for row in out:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
    print(f"\nsuggested: runtime = {args.factor:g} x max_s (minutes, rounded up), mem_mb = "
          f"{args.factor:g} x max_rss_mb (rounded up to 500 MB); "
          f"{sum(r['jobs'] for r in rows)} benchmark rows in "
          f"{', '.join(str(d) for d in benchmark_dirs(args.roots))}")
    if not args.no_documented:
        used = [r["rule"] for r in rows if r["source"] == "documented"]
        for name in used:
            print(f"  {name}: documented {DOCUMENTED[name][0]:g} s ({DOCUMENTED[name][2]})")
    if unassigned:
        print(f"not assigned to a rule ({len(unassigned)}): " + ", ".join(unassigned[:5]),
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
