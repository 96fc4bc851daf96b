"""Co-simulation of the tracked-vehicle FMUs (plant, estimator, controller)
from Python.

- `tracked_fmus.cosim`: a master for FMI 2.0 co-simulation units on top of
  fmpy (`Fmu`, `System`, ordered and Jacobi stepping);
- `tracked_fmus.scenarios`: the closed-loop scenarios, their wiring,
  parameters and metrics;
- `tracked_fmus.campaign`: Monte Carlo campaigns on dask.distributed;
- `tracked_fmus.jobs`: the main job, the many-seed studies, the reference
  results and the benchmark, behind the console command `tracked-fmus`.

The FMU archives are not part of the package: scripts/build.sh writes them
into dist/. Functions that need them take the folder as an argument; the
command line's `--fmus` defaults to `default_fmus()`.
"""

from __future__ import annotations

import os
import pathlib

__version__ = "0.7.0.dev0"

__all__ = ["__version__", "default_fmus", "find_fmus", "campaign_spec"]


def default_fmus() -> pathlib.Path:
    """The folder of the FMU archives when none is given: the environment
    variable TRACKED_FMUS_DIST, else dist/ under the current folder."""
    return pathlib.Path(os.environ.get("TRACKED_FMUS_DIST", "dist"))


def find_fmus(given=None, near=None) -> pathlib.Path:
    """The folder of the FMU archives for a script: `given` (its --fmus) if
    not None, else dist/ in the parent of the folder of `near` (the script's
    `__file__`: a script in examples/ finds the checkout's dist/) if the FMUs
    are there, else `default_fmus()`. Exits with a one-line message if the
    folder has no plant FMU."""
    import sys

    if given is None:
        beside = pathlib.Path(near).resolve().parent.parent / "dist" if near is not None else None
        given = beside if beside is not None and (beside / "TrackedVehiclePlant.fmu").is_file() else default_fmus()
    if not (pathlib.Path(given) / "TrackedVehiclePlant.fmu").is_file():
        sys.exit(f"{given}: no TrackedVehiclePlant.fmu there (pass --fmus DIR or set TRACKED_FMUS_DIST)")
    return pathlib.Path(given)


def campaign_spec(name: str) -> pathlib.Path:
    """The path of a campaign spec shipped with the package (the checkout's
    campaigns/ folder): `name` without `.toml`."""
    from importlib.resources import files

    path = pathlib.Path(str(files("tracked_fmus.campaigns") / f"{name}.toml"))
    if not path.is_file():
        raise FileNotFoundError(f"no campaign spec {name!r} in the package (campaigns/{name}.toml)")
    return path
