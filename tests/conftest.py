"""Shared fixtures: robots and problem descriptions from the project's own configs."""
from pathlib import Path

import pytest
import yaml

from wbto.robots import load_robot

ROOT = Path(__file__).resolve().parents[1]


def config(kind: str, name: str) -> dict:
    return yaml.safe_load((ROOT / "configs" / kind / f"{name}.yaml").read_text())


@pytest.fixture(scope="session")
def talos():
    return load_robot(config("robots", "talos"), "arms_free")


@pytest.fixture(scope="session")
def jump_cfg():
    return config("experiments", "jump_vertical")
