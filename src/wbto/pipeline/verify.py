"""``make verify`` (``python -m wbto.pipeline.verify``): does every saved result load and agree
with its metadata? Lists what to rebuild, with the one command that rebuilds it.

Checked per stage (docs/data-format.md): problem JSONs (knots, x0); solutions (npz and JSON
load, the arrays the later stages read are present, finite and sized by the JSON's knot count);
validations (npz and JSON load, samples match duration / time step); physics checks (JSON loads,
``passed``). A file that fails is reported with the reason and the one command that rebuilds it
and everything downstream.
"""
from __future__ import annotations

import json
import sys
import zipfile
from pathlib import Path

import numpy as np

from ..analysis.io import rebuild_command

SOLUTION_KEYS = ("t", "xs", "us", "K", "knot_kind", "com")
VALIDATION_KEYS = ("t", "q_ref", "q_sim", "tau", "base_sim")


class Broken(Exception):
    """A result file that does not load or contradicts its metadata."""


def _json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise Broken(f"{path}: not readable JSON ({exc.__class__.__name__}: {exc})") from exc
    if not isinstance(data, dict):
        raise Broken(f"{path}: not a JSON object")
    return data


def _npz(path: Path, keys) -> dict:
    try:
        with np.load(path, allow_pickle=False) as npz:
            missing = [k for k in keys if k not in npz.files]
            if missing:
                raise Broken(f"{path}: arrays {missing} missing")
            return {k: np.array(npz[k]) for k in keys}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise Broken(f"{path}: not a readable npz ({exc.__class__.__name__}: {exc})") from exc


def check_problem(path: Path) -> None:
    desc = _json(path)
    if not desc.get("knots") or "x0" not in desc:
        raise Broken(f"{path}: no knots or x0")


def check_solution(npz: Path, meta_path: Path) -> None:
    meta = _json(meta_path)
    arrays = _npz(npz, SOLUTION_KEYS)
    n = meta.get("knots")
    if arrays["us"].shape[0] != n or arrays["xs"].shape[0] != n + 1:
        raise Broken(f"{npz}: {arrays['us'].shape[0]} controls / {arrays['xs'].shape[0]} states "
                     f"but {meta_path} says {n} knots")
    for key in ("xs", "us", "t"):
        if not np.all(np.isfinite(arrays[key])):
            raise Broken(f"{npz}: non-finite values in '{key}'")


def check_validation(npz: Path, meta_path: Path) -> None:
    meta = _json(meta_path)
    arrays = _npz(npz, VALIDATION_KEYS)
    expected = int(round(meta["duration_s"] / meta["sim_dt"])) if "duration_s" in meta else None
    if expected is not None and arrays["t"].shape[0] != expected:
        raise Broken(f"{npz}: {arrays['t'].shape[0]} samples, {meta_path} says "
                     f"{meta['duration_s']} s at {meta['sim_dt']} s")


def check_physics(path: Path) -> None:
    if not _json(path).get("passed", False):
        raise Broken(f"{path}: the plan fails the physics check")


def verify(root: Path = Path(".")) -> list:
    """[(files to remove, reason)] of every broken result below ``root/data``."""
    data = root / "data"
    broken = []

    def run(check, *files):
        present = [f for f in files if f.exists()]
        if len(present) < len(files):
            missing = sorted(str(f) for f in files if not f.exists())
            broken.append((present, f"missing {', '.join(missing)}"))
            return
        try:
            check(*files)
        except Broken as exc:
            broken.append((list(files), str(exc)))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            broken.append((list(files), f"{files[0]}: inconsistent ({exc.__class__.__name__}: {exc})"))

    for path in sorted(data.glob("problems/*/*.json")):
        run(check_problem, path)
    for meta in sorted(data.glob("solutions/*/*/*.json")):
        if meta.name.endswith(".failed.json"):  # a failed re-run kept beside a valid solution
            continue
        run(check_solution, meta.with_suffix(".npz"), meta)
    for meta in sorted(data.glob("validation/*/*/*/*.json")):
        run(check_validation, meta.with_suffix(".npz"), meta)
    for path in sorted(data.glob("checks/*/*/*.json")):
        run(check_physics, path)
    return broken


def main() -> int:
    broken = verify()
    if not broken:
        print("wbto verify: every result in data/ loads and matches its metadata.")
        return 0
    print(f"wbto verify: {len(broken)} result(s) to rebuild:")
    files = []
    for paths, reason in broken:
        print(f"  - {reason}")
        files += [str(p) for p in paths]
    if files:
        print("rebuild them (and what depends on them) with:\n"
              f"  {rebuild_command(' '.join(sorted(set(files))))}")
    else:
        print("rebuild with: make")
    return 1


if __name__ == "__main__":
    sys.exit(main())
