"""Provenance of every result file: config hash, package versions, git revision."""
from __future__ import annotations

import hashlib
import importlib.metadata
import json
import subprocess
from pathlib import Path

PACKAGES = ("pin", "example-robot-data", "proxsuite", "mujoco", "numpy", "scipy", "wbto")


def config_sha256(*configs) -> str:
    """SHA-256 of the canonical JSON of the given config objects (order matters)."""
    text = json.dumps(configs, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def package_versions() -> dict:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def git_revision(path: Path | None = None) -> str:
    """Current commit of the project (with ``-dirty`` when the tree has changes), or ``unknown``."""
    cwd = Path(path or Path(__file__).resolve().parents[2])
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def provenance(*configs) -> dict:
    """Keys added to every JSON result: ``versions``, ``git_revision``, ``config_sha256``."""
    return {"versions": package_versions(), "git_revision": git_revision(),
            "config_sha256": config_sha256(*configs)}
