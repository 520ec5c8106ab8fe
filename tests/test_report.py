"""The pages of the HTML report (wbto.analysis.report) and its rules."""
import hashlib
import re
import subprocess
import sys
from pathlib import Path

from wbto.analysis import report

ROOT = Path(__file__).resolve().parents[1]


def write_benchmark(path: Path, seconds: float, rss: float):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("s\th:m:s\tmax_rss\tmax_vms\n"
                    f"{seconds}\t0:00:01\t{rss}\t100.0\n")


def test_runtimes_from_benchmark_files(tmp_path):
    write_benchmark(tmp_path / "solve/talos/jump_vertical/penalty.tsv", 10.0, 300.0)
    write_benchmark(tmp_path / "solve/talos/jump_vertical/constrained.tsv", 30.0, 500.0)
    write_benchmark(tmp_path / "solve/rh5/jump_vertical/penalty.tsv", 20.0, 200.0)
    write_benchmark(tmp_path / "figures/chapter5/talos/jump_vertical/joint_states.tsv", 2.0, 90.0)
    jobs = report.benchmarks(tmp_path)
    assert len(jobs) == 4 and set(jobs["rule"]) == {"solve", "figures"}
    summary = report.runtime_summary(jobs).set_index("rule")
    assert summary.loc["solve", "jobs"] == 3
    assert summary.loc["solve", "total_s"] == 60.0
    assert summary.loc["solve", "median_s"] == 20.0
    assert summary.loc["solve", "max_rss_mb"] == 500.0
    assert list(report.runtime_summary(jobs)["rule"]) == ["solve", "figures"]  # slowest first
    html = report.runtimes_page(tmp_path)
    assert "4 jobs, 62 s of job time" in html
    assert "talos/jump_vertical/constrained" in html


def test_benchmark_files_are_assigned_to_their_rules(tmp_path):
    write_benchmark(tmp_path / "solve/talos/jump_vertical/penalty.tsv", 10.0, 300.0)
    write_benchmark(tmp_path / "solve/talos/jump_vertical@height=0.2/penalty.tsv", 12.0, 300.0)
    write_benchmark(tmp_path / "figures/chapter5/talos/jump_vertical/joint_states.tsv", 2.0, 90.0)
    write_benchmark(tmp_path / "figures/chapter5/talos/jump_vertical/stability_constrained.tsv",
                    3.0, 90.0)
    write_benchmark(tmp_path / "unknown/x.tsv", 1.0, 1.0)
    rules = {
        "solve": r"logs/benchmarks/solve/(?P<robot>[^/]+)/(?P<experiment>[^/]+)/"
                 r"(?P<solver>penalty|constrained)\.tsv$",
        "fig_joint_states": r"logs/benchmarks/figures/(?P<chapter>[^/]+)/(?P<robot>[^/]+)/"
                            r"(?P<experiment>[^/]+)/joint_states(?P<suffix>(_constrained)?)\.tsv$",
        "fig_stability": r"logs/benchmarks/figures/(?P<chapter>[^/]+)/(?P<robot>[^/]+)/"
                         r"(?P<experiment>[^/]+)/stability(?P<suffix>(_constrained)?)\.tsv$",
    }
    jobs = report.benchmarks(tmp_path, rules).set_index("job")
    assert jobs.loc["solve/talos/jump_vertical@height=0.2/penalty", "rule"] == "solve"
    assert jobs.loc["figures/chapter5/talos/jump_vertical/joint_states", "rule"] == \
        "fig_joint_states"
    assert jobs.loc["figures/chapter5/talos/jump_vertical/stability_constrained", "rule"] == \
        "fig_stability"
    assert jobs.loc["unknown/x", "rule"] == "(unknown)"


def test_a_retried_job_counts_its_last_attempt(tmp_path):
    path = tmp_path / "simulate/talos/x/wbc.tsv"
    write_benchmark(path, 5.0, 10.0)
    with open(path, "a") as handle:
        handle.write("7.5\t0:00:07\t12.0\t100.0\n")
    jobs = report.benchmarks(tmp_path)
    assert jobs["s"].tolist() == [7.5] and jobs["max_rss_mb"].tolist() == [12.0]


def test_table_page_of_a_csv_with_blocks_of_different_widths(tmp_path):
    csv = tmp_path / "jump_table.csv"
    csv.write_text('table,cells\ncharacteristics,jump length,"0.30\\,m"\n'
                   "results,a,b,c,<d>\n")
    frame = report.read_rows(csv)
    assert list(frame.columns) == ["table", "cells", "(3)", "(4)", "(5)"]
    assert frame.iloc[0].tolist() == ["characteristics", "jump length", "0.30\\,m", "", ""]
    html = report.table_page(csv, "chapter5: jump_table")
    assert "&lt;d&gt;" in html and "<d>" not in html  # cells are escaped
    assert "jump_table.csv (2 rows)" in html


def test_provenance_page_lists_every_config_with_its_hash(tmp_path):
    html = report.provenance_page(ROOT, tmp_path / "no_solutions")
    for path in sorted((ROOT / "configs").rglob("*.yaml")):
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        assert str(path.relative_to(ROOT)) in html and digest in html
    for package in ("pin", "mujoco", "proxsuite", "snakemake"):
        assert f"<td>{package}</td>" in html
    assert re.search(r"<p>[0-9a-f]{40}(-dirty)?</p>|<p>unknown</p>", html)


def test_solution_provenance_reads_the_solution_jsons(tmp_path):
    sol = tmp_path / "talos" / "jump_vertical"
    sol.mkdir(parents=True)
    (sol / "penalty.json").write_text('{"status": "converged", "task_achieved": true, '
                                      '"config_sha256": "' + "ab" * 32 + '", '
                                      '"git_revision": "1234"}')
    (sol / "penalty.failed.json").write_text("{}")
    frame = report.solution_provenance(tmp_path)
    assert frame.to_dict("records") == [{
        "robot": "talos", "experiment": "jump_vertical", "solver": "penalty",
        "status": "converged", "task_achieved": True, "config_sha256": "ab" * 8,
        "git_revision": "1234"}]


def test_every_figure_rule_is_in_the_report():
    """Each figure rule marks its PDF with report() and has its caption file."""
    text = (ROOT / "workflow/rules/figures.smk").read_text()
    rules = re.findall(r"(?m)^rule (\w+):", text)
    assert len(rules) >= 14
    for rule in rules:
        body = text.split(f"rule {rule}:", 1)[1].split("\nrule ", 1)[0]
        assert "pdf=report(" in body, rule
        assert f'caption="../report/figures/{rule}.rst"' in body, rule
        assert (ROOT / "workflow/report/figures" / f"{rule}.rst").is_file(), rule


def test_report_assets_in_the_dag():
    exe = Path(sys.executable).with_name("snakemake")
    out = subprocess.run([str(exe), "--quiet", "rules", "--dry-run", "report_assets"],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    text = out.stdout + out.stderr
    for rule in ("report_table", "report_runtimes", "report_provenance"):
        assert re.search(rf"^{rule}\s+\d+", text, flags=re.M), rule
