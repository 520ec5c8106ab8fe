"""Remove Snakemake's lock of this project when no Snakemake process owns it (run by `make`).

An interrupted `make` (SIGINT, SIGKILL, a closed terminal) can leave `.snakemake/locks/`, after
which every new run stops with "Directory cannot be locked". A lock is stale when no running
process has this project as its working directory and `snakemake` on its command line; then
it is removed with `snakemake --unlock` and one line says so. A live run is never unlocked: the
script says which process holds the lock and exits 1.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def snakemake_processes(project: Path) -> list:
    """(pid, command line) of running Snakemake processes whose working directory is
    ``project`` (Linux /proc; elsewhere nothing is found and the lock is kept)."""
    found = []
    for entry in Path("/proc").glob("[0-9]*"):
        try:
            if int(entry.name) == os.getpid():
                continue
            argv = (entry / "cmdline").read_bytes().decode(errors="replace").split("\0")
            # the Snakemake executable itself (not a job script it left in .snakemake/scripts/)
            if not any(Path(arg).name == "snakemake" for arg in argv[:2]):
                continue
            cmd = " ".join(argv)
            if Path(os.readlink(entry / "cwd")).resolve() == project:
                found.append((int(entry.name), cmd.strip()))
        except (OSError, ValueError):
            continue
    return found


def main(snakemake: str) -> int:
    project = Path.cwd().resolve()
    locks = project / ".snakemake" / "locks"
    if not locks.is_dir() or not any(locks.iterdir()):
        return 0
    owners = snakemake_processes(project)
    if owners:
        pid, cmd = owners[0]
        print(f"wbto: the workflow is locked by a running Snakemake (pid {pid}: {cmd[:120]}); "
              "wait for it to finish or stop it first.", file=sys.stderr)
        return 1
    print("wbto: removing a stale Snakemake lock left by an interrupted run "
          "(no Snakemake process owns it).", file=sys.stderr)
    return subprocess.run([snakemake, "--unlock", "--cores", "1"], stdout=subprocess.DEVNULL,
                          check=False).returncode


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "snakemake"))
