"""What the benchmark scripts record about the machine and the project's runtime."""
from __future__ import annotations

import importlib.metadata
from pathlib import Path

PACKAGES = ("numpy", "scipy", "pin", "proxsuite", "example-robot-data", "wbto")


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo`` ("unknown" where there is none)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def package_versions(names=PACKAGES) -> dict:
    """{name: installed version or None} in this interpreter."""
    versions = {}
    for name in names:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions
