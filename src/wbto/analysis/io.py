"""Loading saved pipeline data (npz/json/yaml) and logging helpers for the workflow scripts.

Everything here reads files written by earlier stages only; nothing recomputes a solution.
"""
from __future__ import annotations

import contextlib
import json
import logging
import sys
import traceback
import zipfile
from pathlib import Path

import numpy as np
import yaml


def rebuild_command(files: str) -> str:
    """The command that rebuilds ``files`` (space-separated paths) and then everything that
    depends on them (``--force``: the files' own rules run even if they exist; the newer files
    then make ``make`` re-run their dependents)."""
    return f".venv/bin/snakemake --cores 2 --force {files} && make"


class CorruptInput(Exception):
    """A stage input that does not load (truncated, overwritten, not what its name says). The
    message names the file and the one command that rebuilds it."""

    def __init__(self, path, reason):
        path = Path(path)
        pair = [p for p in (path.with_suffix(".npz"), path.with_suffix(".json"))
                if p != path and p.exists()] if path.suffix in (".npz", ".json") else []
        files = " ".join(str(p) for p in [path] + pair)
        super().__init__(f"{path} is corrupt or truncated ({reason}); rebuild it and "
                         f"everything that depends on it with: {rebuild_command(files)}")


def load_npz(path) -> dict:
    """All arrays of an npz file as a dict (string arrays stay numpy string arrays).

    Raises :class:`CorruptInput` when the file does not load."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: np.array(data[key]) for key in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise CorruptInput(path, f"{type(exc).__name__}: {exc}") from exc


def load_json(path) -> dict:
    """A JSON object; raises :class:`CorruptInput` when the file does not parse."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CorruptInput(path, f"{type(exc).__name__}: {exc}") from exc
    if not isinstance(data, dict):
        raise CorruptInput(path, "not a JSON object")
    return data


def load_yaml(path) -> dict:
    return yaml.safe_load(Path(path).read_text())


def load_experiment_config(path) -> dict:
    """An experiment config as written, with its ``extends`` resolved (a variant such as
    ``jump_vertical_thesis.yaml`` lists only the keys that differ from its base)."""
    from wbto.config.validate import read_experiment

    return read_experiment(path)


def load_robot_config(path) -> dict:
    """A robot config, validated, with its sole rectangle resolved (``sole: {from:
    collision}`` -> ``length``, ``width`` from the URDF's collision geometry)."""
    from wbto.config import load_config

    return load_config(path, "robot")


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

    A :class:`CorruptInput` ends the script with its one-line message (in the log and on the
    terminal) and exit status 1, without a traceback; any other exception is written to the log
    with its traceback and re-raised.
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
        except CorruptInput as exc:
            print(f"wbto: {exc}", file=log, flush=True)
            print(f"wbto: {exc}", file=sys.__stderr__, flush=True)
            raise SystemExit(1) from None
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
