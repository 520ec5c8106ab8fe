"""Atomic writes of stage outputs: a failed or interrupted run never leaves a half file."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np


def atomic_write(path, write) -> None:
    """Call ``write(binary file object)`` on a temporary file next to ``path``, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json(path, obj) -> None:
    text = json.dumps(obj, indent=1, allow_nan=False) + "\n"
    atomic_write(path, lambda f: f.write(text.encode()))


def write_timing(path, timings: dict) -> None:
    """Run times of a stage (wall-clock seconds, real-time factors) go to their own file
    (``logs/timings/...`` in the workflow), so that the result files themselves are identical on
    every rebuild. Nothing is written when ``path`` is None."""
    if path is not None:
        write_json(path, timings)


def portable_path(path) -> str:
    """``path`` relative to the working directory when it lies below it (results must not
    depend on the folder the project was cloned into), else as given."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def write_npz(path, arrays: dict) -> None:
    atomic_write(path, lambda f: np.savez_compressed(f, **arrays))
