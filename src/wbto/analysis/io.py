"""Loading saved pipeline data (npz/json/yaml) and logging helpers for the workflow scripts.

Everything here reads files written by earlier stages only; nothing recomputes a solution.
"""
from __future__ import annotations

import contextlib
import json
import logging
import sys
import traceback
from pathlib import Path

import numpy as np
import yaml


def load_npz(path) -> dict:
    """All arrays of an npz file as a dict (string arrays stay numpy string arrays)."""
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def load_json(path) -> dict:
    return json.loads(Path(path).read_text())


def load_yaml(path) -> dict:
    return yaml.safe_load(Path(path).read_text())


def load_solution(npz_path, json_path) -> tuple:
    """(arrays, metadata) of a solution ``{solver}.npz`` + ``{solver}.json``."""
    return load_npz(npz_path), load_json(json_path)


def actuated_joint_names(meta: dict, nu: int) -> list:
    """Joint names from the metadata's ``actuated_joints`` (or ``joint i`` when absent)."""
    names = list(meta.get("actuated_joints") or [])
    return names if len(names) == nu else [f"joint {i}" for i in range(nu)]


def joint_positions(arrays: dict) -> np.ndarray:
    """(N+1, nu) actuated joint angles from ``xs`` (q = base pos 3, quat 4, joints)."""
    xs, nu = arrays["xs"], arrays["us"].shape[1]
    return xs[:, 7:7 + nu]


def joint_velocities(arrays: dict) -> np.ndarray:
    """(N+1, nu) actuated joint velocities from ``xs`` (v = base 6, joints)."""
    xs, nu = arrays["xs"], arrays["us"].shape[1]
    nq = 7 + nu
    return xs[:, nq + 6:nq + 6 + nu]


def yaw_of(quaternion) -> float:
    """Yaw (rad) of a quaternion (x, y, z, w)."""
    x, y, z, w = quaternion
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


@contextlib.contextmanager
def logged(log_path):
    """Send stdout, stderr and ``logging`` of a workflow script to its log file.

    An exception is written to the log with its traceback and re-raised.
    """
    if log_path is None:
        yield
        return
    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "w") as log, contextlib.redirect_stdout(log), \
            contextlib.redirect_stderr(log):
        handler = logging.StreamHandler(log)
        handler.addFilter(lambda record: record.levelno >= logging.WARNING or not
                          record.name.startswith(("fontTools", "matplotlib", "PIL")))
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        root = logging.getLogger()
        old_handlers, old_level = root.handlers[:], root.level
        root.handlers, root.level = [handler], logging.INFO
        try:
            yield
        except BaseException:
            traceback.print_exc(file=log)
            log.flush()
            raise
        finally:
            root.handlers, root.level = old_handlers, old_level


def log_of(snakemake) -> str | None:
    """The first log file of a Snakemake job, or None."""
    return snakemake.log[0] if len(snakemake.log) else None


if __name__ == "__main__":  # pragma: no cover
    sys.exit("wbto.analysis.io is a library")
