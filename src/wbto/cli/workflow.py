"""Running the project's Snakemake workflow from the command line (``wbto build``, ``wbto report``).

The library never imports the workflow: Snakemake runs as a child process on the project's
``Snakefile``, and its output is read line by line. A progress bar shows the finished steps; the
full output goes to ``logs/wbto/<command>.log``; when Snakemake fails, its error blocks (rule,
log file, message) are printed, as in a plain ``snakemake`` run.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from .progress import ProgressStream

# the targets of Snakefile (README "Per-chapter targets"); any output file is a target too
NAMED_TARGETS = ("all", "results", "chapter3", "chapter4", "chapter5", "chapter6", "thesis",
                 "videos")
SLURM_PROFILE = Path("workflow/profiles/slurm")


class ProjectNotFound(RuntimeError):
    """No ``Snakefile`` + ``configs/config.yaml`` in the folder or any parent."""


def project_root(start: Path | None = None) -> Path:
    """The project folder: ``start`` (default: the current folder) or its nearest parent that
    holds ``Snakefile`` and ``configs/config.yaml``."""
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "Snakefile").is_file() and (folder / "configs" / "config.yaml").is_file():
            return folder
    raise ProjectNotFound(
        f"no wbto project at or above {here} (a folder with Snakefile and configs/config.yaml); "
        "run wbto inside the project or pass --directory")


def snakemake_executable() -> str:
    """The ``snakemake`` beside this Python (the project's venv), else the one on PATH."""
    beside = Path(sys.executable).with_name("snakemake")
    if beside.exists():
        return str(beside)
    found = shutil.which("snakemake")
    if found is None:
        raise FileNotFoundError("snakemake is not installed (make install)")
    return found


def command(targets, cores: int = 2, dry_run: bool = False, profile: str | None = None,
            extra=(), config=()) -> list:
    """The Snakemake command line of ``wbto build``. ``config``: ``key=value`` entries of
    Snakemake's ``--config``, placed after the targets (before them ``--config`` would take the
    targets as entries)."""
    cmd = [snakemake_executable(), "--rerun-incomplete", "--cores", str(int(cores))]
    if profile == "slurm":
        cmd += ["--workflow-profile", str(SLURM_PROFILE)]
    elif profile:
        cmd += ["--workflow-profile", str(profile)]
    if dry_run:  # the job table and the reasons, not every job
        cmd += ["--quiet", "rules", "--dry-run"]
    cmd = cmd + list(extra) + list(targets)
    return cmd + ["--config", *config] if config else cmd


# the first line of a Snakemake error report: "Error in rule solve:", "MissingRuleException:",
# "WorkflowError:", ...
ERROR_LINE = re.compile(r"^(Error\b|[A-Za-z]+(Exception|Error)\b)")


def error_blocks(lines) -> list:
    """The lines of Snakemake's error reports: from an error line (:data:`ERROR_LINE`, a
    ``wbto:`` message of the workflow) to the next blank line."""
    out, inside = [], False
    for line in lines:
        starts = (ERROR_LINE.match(line) is not None
                  or "Exiting because a job execution failed" in line
                  or line.startswith("wbto:"))
        if starts:
            inside = True
        if inside:
            if not line.strip():
                inside = False
                out.append("")
                continue
            out.append(line)
    return out


def run(cmd: list, root: Path, name: str, verbose: bool = False, out=None) -> int:
    """Run ``cmd`` in ``root``; progress on ``out`` (stderr), the full text in
    ``root/logs/wbto/<name>.log``. Returns the exit status (errors printed when nonzero)."""
    out = out if out is not None else sys.stderr
    log_path = root / "logs" / "wbto" / f"{name}.log"
    log_path.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    lines = []
    with open(log_path, "w") as log:
        stream = ProgressStream(out, quiet=not verbose, log=log)
        log.write("$ " + " ".join(cmd) + "\n")
        process = subprocess.Popen(cmd, cwd=root, env=env, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True, bufsize=1)
        for line in process.stdout:
            line = line.rstrip("\n")
            lines.append(line)
            stream.line(line)
        status = process.wait()
        stream.finish()
    if status != 0 and not verbose:
        for line in error_blocks(lines) or lines[-20:]:
            print(line, file=out)
    try:
        shown = log_path.relative_to(Path.cwd())
    except ValueError:
        shown = log_path
    print(f"wbto {name}: {'done' if status == 0 else f'FAILED (exit {status})'}; full "
          f"Snakemake output in {shown}", file=out)
    return status
