"""Shared fixtures: the packaged FMUs (built by scripts/build.sh into dist/, or
the folder named by the environment variable FMU_DIST)."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent

DIST = pathlib.Path(os.environ.get("FMU_DIST", ROOT / "dist"))


def fmu_path(name: str) -> pathlib.Path:
    path = DIST / f"{name}.fmu"
    if not path.exists():
        pytest.fail(f"{path} is missing: run scripts/build.sh first (scripts/test.sh does)")
    return path


@pytest.fixture(scope="session")
def plant_fmu() -> pathlib.Path:
    return fmu_path("TrackedVehiclePlant")


@pytest.fixture(scope="session")
def controller_fmu() -> pathlib.Path:
    return fmu_path("TrackedVehicleController")


@pytest.fixture(scope="session")
def fmus() -> pathlib.Path:
    """The folder of the three packaged FMUs (each checked to be there)."""
    for name in ("TrackedVehiclePlant", "TrackedVehicleController", "TrackedVehicleEstimator"):
        fmu_path(name)
    return DIST
