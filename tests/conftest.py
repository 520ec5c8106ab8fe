"""Shared fixtures: robots and problem descriptions from the project's own configs."""
import importlib.util
from pathlib import Path

import pytest
import yaml

from wbto.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]


def load_script(path: str, name: str):
    """The workflow script at ``path`` (relative to the project root) imported as module
    ``name`` (its ``if "snakemake" in globals()`` entry point does not run)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def config(kind: str, name: str) -> dict:
    return yaml.safe_load((ROOT / "configs" / kind / f"{name}.yaml").read_text())


@pytest.fixture(scope="session")
def talos():
    return load_robot(config("robots", "talos"), "arms_free")


@pytest.fixture(scope="session")
def jump_cfg():
    return config("experiments", "jump_vertical")


def write_short_jump(folder: Path, modes=("penalty", "constrained"), height: float = 0.03):
    """A short Talos-sized vertical jump for fast pipeline tests, written into ``folder``:
    0.15 s ground, a ``height`` flight, the touchdown, 0.05 s recovery (about 1 s to solve);
    solver configs of ``modes`` quiet and capped at 100 iterations. Returns (experiment path,
    {mode: solver config path})."""
    exp = config("experiments", "jump_vertical")
    ground, flight, touchdown, recovery = exp["phases"][:4]
    exp["jump"]["height"] = height
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                     dict(recovery, duration=0.05)]
    path = folder / "jump_vertical.yaml"
    path.write_text(yaml.safe_dump(exp))
    solvers = {}
    for mode in modes:
        solvers[mode] = folder / f"{mode}.yaml"
        solvers[mode].write_text(yaml.safe_dump(dict(config("solvers", mode), verbose=False,
                                                     max_iterations=100)))
    return path, solvers
