"""Drive the packaged FMUs through fmpy, as an FMI 2.0 co-simulation importer
(or FMI 3.0, for the archives of dist/fmi3/: `Fmu` follows the archive's version).

Used by the main job, the studies, the tests and the benchmarks.

- `fmu`: one `Fmu` is one FMU instance (fmpy's `FMU2Slave` or `FMU3Slave`) with a logger
  of its own (every message it logs is kept in `Fmu.messages`, already
  formatted by fmpy's native printf proxy, as an importer would show it),
  its life cycle (`setup`, `enter_initialization`, `exit_initialization`,
  or all three in `initialize`), values by name, and `run` for one FMU alone.
- `system`: a `System` of instances connected output -> input, initialised
  and stepped together by the ``"ordered"`` (fmpy, OMSimulator) or
  ``"jacobi"`` (libcosim, PyFMI) master.
- `capi`: the FMUs' C functions called directly through ctypes, with
  arguments built once, for the stepping loop.
"""

from fmpy.fmi1 import FMICallException

from .fmu import STATUS, Fmu, LogMessage, run, status_of, unpacked
from .system import MASTERS, Change, Connection, System

__all__ = ["Change", "Connection", "Fmu", "FMICallException", "LogMessage", "MASTERS", "STATUS", "System", "run",
           "status_of", "unpacked"]
