"""The code stamps of the workflow (workflow/rules/common.smk `code_stamp`, docs/workflow.md):
a rule takes one stamp file per code group as input `code` instead of the group's source files,
and a change of a source file must still make the outputs of the rules that depend on it out of
date (and only those). Checked with `snakemake -n` in a copy of the project whose outputs are
made up to date by hand (no job runs)."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"
STAMPS = ".snakemake/wbto/code"

PROBLEM = "data/problems/talos/jump_vertical.json"
SOLUTION = ["data/solutions/talos/jump_vertical/penalty.npz",
            "data/solutions/talos/jump_vertical/penalty.json"]
FIGURE = ["figures/chapter5/talos/jump_vertical/joint_states.pdf",
          "figures/chapter5/talos/jump_vertical/joint_states.json"]
TARGETS = [PROBLEM, *SOLUTION, *FIGURE]


def project_copy(tmp_path: Path) -> Path:
    """The files the workflow reads at parse time and as inputs, in a folder of their own."""
    work = tmp_path / "work"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build", "*.so")
    for name in ("Snakefile", "CMakeLists.txt"):
        if (ROOT / name).is_file():
            work.mkdir(exist_ok=True)
            shutil.copy2(ROOT / name, work / name)
    for name in ("workflow", "configs", "src", "thesis"):
        shutil.copytree(ROOT / name, work / name, ignore=ignore)
    return work


def dry_run(work: Path) -> set:
    """The rules `snakemake -n` schedules for TARGETS (talos only: no RH5 model to load)."""
    cmd = [str(SNAKEMAKE) if SNAKEMAKE.exists() else "snakemake", "-n", "--cores", "1",
           "--nolock", "--config", "robots=[talos]", "--", *TARGETS]
    result = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=120,
                            env={**os.environ, "WBTO_RH5_DIR": str(work / "no_rh5")})
    out = result.stdout + result.stderr
    assert result.returncode == 0, out
    rules = set(re.findall(r"^rule (\w+):", out, flags=re.M))
    assert rules or "Nothing to be done" in out, out
    return rules


def build_by_hand(work: Path) -> None:
    """Every target present and newer than its inputs, in DAG order: a few milliseconds after
    the newest stamp and after now (inputs outside the copy, e.g. the robot's URDF in the venv,
    may be newer than the sources: a venv installed after the checkout); a stamp written
    later, by a change, is newer than them."""
    newest = max([p.stat().st_mtime_ns for p in (work / STAMPS).iterdir()] + [time.time_ns()])
    for offset, files in enumerate(([PROBLEM], SOLUTION, FIGURE), start=1):
        for rel in files:
            path = work / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"")
            os.utime(path, ns=(newest + offset * 1_000_000, newest + offset * 1_000_000))


def edit(path: Path) -> None:
    path.write_text(path.read_text() + "\n# an edit\n")


def test_a_changed_source_file_reruns_the_rules_that_depend_on_it(tmp_path):
    work = project_copy(tmp_path)
    assert dry_run(work) == {"generate", "solve", "fig_joint_states"}  # nothing built yet
    stamps = work / STAMPS
    assert {p.name for p in stamps.iterdir()} >= {"generate.sha256", "solve.sha256",
                                                   "simulate.sha256", "render.sha256",
                                                   "analysis.sha256"}
    text = (stamps / "generate.sha256").read_text()
    assert "src/wbto/problems/jump.py" in text
    # a first stamp is as old as the newest file of its group (outputs built before the stamps
    # existed stay up to date exactly when they are newer than every file of the group)
    files = [work / line.split("  ", 1)[1] for line in text.splitlines()[1:]]
    assert (stamps / "generate.sha256").stat().st_mtime_ns == max(
        f.stat().st_mtime_ns for f in files)
    build_by_hand(work)
    assert dry_run(work) == set()

    # a touch (or a checkout) that leaves the bytes as they were: nothing to do, stamp unmoved
    mtime = (stamps / "generate.sha256").stat().st_mtime_ns
    future = time.time() + 100
    os.utime(work / "src/wbto/problems/jump.py", (future, future))
    assert dry_run(work) == set()
    assert (stamps / "generate.sha256").stat().st_mtime_ns == mtime

    # problem building code: the problem, its solution and the figure of it
    edit(work / "src/wbto/problems/jump.py")
    assert dry_run(work) == {"generate", "solve", "fig_joint_states"}
    build_by_hand(work)
    assert dry_run(work) == set()

    # the code that makes a sweep point's config (its apex rows, its limits): the problem too
    assert "src/wbto/pipeline/sweep.py" in (stamps / "generate.sha256").read_text()
    edit(work / "src/wbto/pipeline/sweep.py")
    assert dry_run(work) == {"generate", "solve", "fig_joint_states"}
    build_by_hand(work)

    # solver code, and a new C++ source of the native extension: the solve and its figure
    edit(work / "src/wbto/solvers/box_qp.py")
    assert dry_run(work) == {"solve", "fig_joint_states"}
    build_by_hand(work)
    native = work / "src/native/extra_for_test.cpp"
    native.parent.mkdir(parents=True, exist_ok=True)
    native.write_text("// a new source file\n")
    assert dry_run(work) == {"solve", "fig_joint_states"}
    assert "src/native/extra_for_test.cpp" in (stamps / "solve.sha256").read_text()
    build_by_hand(work)

    # the bisection of the boundary is not a solve's code: an edit of it re-runs no solve
    assert "src/wbto/pipeline/boundary.py" not in (stamps / "solve.sha256").read_text()
    assert "src/wbto/pipeline/boundary.py" in (stamps / "boundary.sha256").read_text()

    # analysis code: the figure only; a removed source file counts as a change too
    edit(work / "src/wbto/analysis/plotting.py")
    assert dry_run(work) == {"fig_joint_states"}
    build_by_hand(work)
    native.unlink()
    assert dry_run(work) == {"solve", "fig_joint_states"}


def test_rules_take_stamps_not_source_lists():
    """The overhead this file is about: no rule takes a code group's files one by one."""
    for path in sorted((ROOT / "workflow" / "rules").glob("*.smk")):
        text = path.read_text()
        assert "*CODE_" not in text, path
        if path.name != "common.smk":
            assert "library(" not in text, path
