"""The ``wbto`` command line: help, progress display, errors before any work, and the stages
run end to end (solve -> check -> simulate) on the vertical jump."""
import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wbto.cli import main, workflow
from wbto.cli.progress import ProgressStream, bar

ROOT = Path(__file__).resolve().parents[1]
WBTO = Path(sys.executable).with_name("wbto")


def run_main(argv, capsys):
    status = main(argv)
    out = capsys.readouterr()
    return status, out.out, out.err


def test_help_lists_the_commands():
    assert WBTO.exists(), "the wbto entry point is not installed (pip install -e .)"
    text = subprocess.run([str(WBTO), "--help"], capture_output=True, text=True,
                          check=True).stdout
    for command in ("build", "solve", "simulate", "check", "report"):
        assert f"    {command} " in text
    sub = subprocess.run([str(WBTO), "solve", "--help"], capture_output=True, text=True,
                         check=True).stdout
    assert "--solver" in sub and "--out" in sub


def test_progress_bar_in_place_on_a_terminal():
    out = io.StringIO()
    stream = ProgressStream(out, tty=True)
    stream.write("[simulate] talos: t = 1.00 / 4.00 s\n[simulate] talos: t = 2.00 / 4.00 s\n")
    stream.write("a normal line\n")
    stream.finish()
    text = out.getvalue()
    assert text.count("\r") == 2
    assert f"{bar(0.5)} 2.00/4.00 s (50%)" in text
    # the bar is ended before other text
    assert "(50%)" in text and text.rstrip().endswith("a normal line")
    assert "\n" in text.split("(50%)")[1][:80]


def test_progress_into_a_log_prints_every_ten_percent_and_passes_other_lines():
    out = io.StringIO()
    stream = ProgressStream(out, tty=False)
    for k in range(1, 41):
        stream.write(f"{k} of 40 steps ({100 * k // 40}%) done\n")
    stream.write("rule solve:\n")
    for it in range(1, 26):
        stream.write(f"[fddp] iter {it:4d} cost 1.0e+00 stop 1.0e-03\n")
    stream.finish()
    lines = out.getvalue().splitlines()
    build = [line for line in lines if line.startswith("build ")]
    assert len(build) == 11  # 0 %, 10 %, ..., 100 %: one line per step of 10 %
    assert build[-1].endswith("40/40 (100%)")
    assert "rule solve:" in lines
    iterations = [line for line in lines if line.startswith("solve fddp")]
    assert iterations == ["solve fddp: iteration 1", "solve fddp: iteration 10",
                          "solve fddp: iteration 20"]


def test_quiet_stream_keeps_only_progress_and_logs_everything():
    out, log = io.StringIO(), io.StringIO()
    stream = ProgressStream(out, tty=False, quiet=True, log=log)
    stream.write("noise\n1 of 2 steps (50%) done\nmore noise")
    stream.finish()
    assert "noise" not in out.getvalue() and "1/2 (50%)" in out.getvalue()
    assert log.getvalue() == "noise\n1 of 2 steps (50%) done\nmore noise\n"


def test_error_blocks_of_a_failed_snakemake_run():
    lines = ["Building DAG of jobs...", "rule solve:", "    jobid: 3", "",
             "Error in rule solve:", "    jobid: 3",
             "    log: logs/solve/talos/jump_vertical/penalty.log (check log file(s) for error "
             "details)", "", "Finished jobid: 4", "MissingRuleException:",
             "No rule to produce data/x.txt", "", "3 of 9 steps (33%) done"]
    blocks = workflow.error_blocks(lines)
    assert "Error in rule solve:" in blocks
    assert any("logs/solve/talos/jump_vertical/penalty.log" in b for b in blocks)
    assert "No rule to produce data/x.txt" in blocks
    assert "Finished jobid: 4" not in blocks and "rule solve:" not in blocks


def test_commands_of_the_workflow():
    cmd = workflow.command(["chapter5"], cores=3, profile="slurm")
    assert cmd[1:] == ["--rerun-incomplete", "--cores", "3", "--workflow-profile",
                       "workflow/profiles/slurm", "chapter5"]
    assert "--dry-run" in workflow.command(["all"], dry_run=True)


def test_project_root_is_found_from_a_subfolder_and_refused_elsewhere(tmp_path):
    assert workflow.project_root(ROOT / "src" / "wbto") == ROOT
    with pytest.raises(workflow.ProjectNotFound, match="no wbto project"):
        workflow.project_root(tmp_path)


@pytest.mark.parametrize("argv, words", [
    (["solve", "jump_sideways"], ["EXPERIMENT = 'jump_sideways'", "jump_vertical"]),
    (["solve", "jump_vertical", "--robot", "atlas"], ["--robot = 'atlas'", "talos"]),
    (["solve", "missing.yaml"], ["EXPERIMENT = 'missing.yaml'", "no such file"]),
    (["simulate", "nothing.npz"], ["PLAN = 'nothing.npz'", "npz and its JSON"]),
    (["check", "nothing.npz"], ["PLAN = 'nothing.npz'"]),
])
def test_bad_input_is_named_before_any_work(argv, words, capsys):
    status, _, err = run_main(["-C", str(ROOT), *argv], capsys)
    assert status == 2
    for word in words:
        assert word in err


def test_check_of_a_data_tree(tmp_path, capsys):
    (tmp_path / "Snakefile").write_text("")
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "config.yaml").write_text("{}\n")
    status, out, _ = run_main(["-C", str(tmp_path), "check"], capsys)
    assert status == 0 and "loads and matches" in out
    solution = tmp_path / "data" / "solutions" / "talos" / "jump_vertical"
    solution.mkdir(parents=True)
    (solution / "penalty.json").write_text(json.dumps({"status": "converged"}))
    (solution / "penalty.npz").write_bytes(b"not an npz")
    status, out, _ = run_main(["-C", str(tmp_path), "check"], capsys)
    assert status == 1 and "1 result(s) to rebuild" in out and "penalty.npz" in out


def test_dry_run_build_lists_the_jobs(capsys):
    status, _, err = run_main(["-C", str(ROOT), "build", "--dry-run", "chapter3"], capsys)
    assert status == 0
    assert "Job stats" in err and "table_modes" in err


def test_solve_check_simulate_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    status, text, err = run_main(["-C", str(ROOT), "solve", "jump_vertical", "--out", str(out)],
                                 capsys)
    assert status == 0, err
    meta = json.loads((out / "penalty.json").read_text())
    assert meta["status"] == "converged" and meta["task_achieved"] is True
    assert "solve fddp: iteration 10" in err  # the progress of the iterations
    assert f"-> {out / 'penalty.json'}" in text

    status, text, _ = run_main(["-C", str(ROOT), "check", str(out / "penalty.npz")], capsys)
    assert status == 0 and "physics check passed" in text
    assert json.loads((out / "penalty.check.json").read_text())["passed"] is True

    status, text, err = run_main(["-C", str(ROOT), "simulate", str(out / "penalty.npz"),
                                  "--controller", "wbc"], capsys)
    assert status == 0
    result = json.loads((out / "penalty_validation" / "wbc.json").read_text())
    assert result["upright"] is True and "upright" in text
    assert "simulate talos [" in err and "(100%)" not in err.splitlines()[0]
    q = np.load(out / "penalty_validation" / "wbc.npz")["q_sim"]
    assert q.shape[0] > 1000  # the 1 kHz simulation of the motion and its hold


@pytest.mark.parametrize("argv, target", [
    (["solve", "jump_vertical", "--robot", "g1", "--solver", "penalty"],
     "data/solutions/g1/jump_vertical/penalty.json"),
    (["simulate", "jump_vertical", "--robot", "g1", "--controller", "wbc"],
     "data/validation/g1/jump_vertical/penalty/wbc.json")])
def test_a_robot_outside_the_build_list_is_built_alone(monkeypatch, argv, target):
    """`wbto solve/simulate --robot NAME` for a robot of configs/robots that config.yaml's
    `robots` does not name (G1): the workflow is asked for that robot alone (--config
    robots=[g1], after the targets), and that command line is a valid plan (dry run)."""
    seen = []
    monkeypatch.setattr(workflow, "run", lambda cmd, root, stage, verbose=False:
                        seen.append(cmd) or 0)
    assert main(["-C", str(ROOT), *argv]) == 0
    (cmd,) = seen
    assert cmd[-2:] == ["--config", "robots=[g1]"] and cmd.index(target) < cmd.index("--config")
    result = subprocess.run(cmd + ["--dry-run", "--nolock"], cwd=ROOT, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert target in result.stdout
    # a robot of the list is asked for as before
    seen.clear()
    assert main(["-C", str(ROOT), argv[0], argv[1], "--robot", "talos", *argv[4:]]) == 0
    assert "--config" not in seen[0]
