"""demcal: a fast, verified Discrete Element Method engine for calibrating bulk materials.

The engine is compiled Rust (``demcal._core``); this package re-exports it and adds the Python
side (scenes, measurement, calibration, the ``demcal`` command line).
"""

from __future__ import annotations

from demcal import cohesion, motion, rolling, vtk
from demcal._core import Simulation, __version__
from demcal.errors import (CheckpointError, DemError, EngineFault, GeometryError, GeometryWarning, ParameterError, SimulationBusy,
                           SimulationDiverged, TimeStepWarning)

__all__ = [
    "Simulation",
    "cohesion",
    "rolling",
    "motion",
    "vtk",
    "CheckpointError",
    "GeometryError",
    "GeometryWarning",
    "DemError",
    "ParameterError",
    "SimulationDiverged",
    "SimulationBusy",
    "EngineFault",
    "TimeStepWarning",
    "__version__",
]
