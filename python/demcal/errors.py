"""The exception tree of demcal.

Every error the engine raises is a :class:`DemError`. Bad parameters raise
:class:`ParameterError`, which is also a :class:`ValueError`, with ``parameter`` and ``value``
attributes; a run that diverges raises :class:`SimulationDiverged` naming the step and the
particle, and the simulation keeps the state it had before the failing step. No Rust panic
reaches Python as such: one becomes an :class:`EngineFault`.
"""

from __future__ import annotations

__all__ = ["DemError", "ParameterError", "GeometryError", "SimulationDiverged", "CheckpointError", "SimulationBusy", "EngineFault",
           "TimeStepWarning", "GeometryWarning", "parameter_error"]


class DemError(Exception):
    """Base class of all demcal errors."""


class ParameterError(DemError, ValueError):
    """A parameter is out of range; the simulation is unchanged.

    Attributes: ``parameter`` (the argument's name) and ``value`` (the offending value, as text).
    """

    parameter: str
    value: str


class GeometryError(DemError, ValueError):
    """Wall geometry is unusable: a missing or corrupt STL file, a mesh with no valid triangle.

    Attribute: ``source`` (the file or argument at fault).
    """

    source: str


class SimulationDiverged(DemError):
    """The state became non-finite during a step.

    Attributes: ``step`` (steps completed before the failing one), ``time`` (s), ``particle``
    (stable id) and ``quantity`` (``position``, ``velocity`` or ``angular velocity``). The
    simulation keeps the last good state.
    """

    step: int
    time: float
    particle: int
    quantity: str


class CheckpointError(DemError, OSError):
    """A checkpoint could not be written or read (missing, not a checkpoint, another format
    version, truncated). Attribute: ``path``.
    """

    path: str


class SimulationBusy(DemError, RuntimeError):
    """Another thread is stepping or using this simulation: one simulation runs one call at a
    time (step different simulations from different threads instead). Nothing was changed."""


class EngineFault(DemError, RuntimeError):
    """An internal error in the engine (a Rust panic: a bug, please report it). The simulation
    it happened in refuses every further step, change and save, so its broken state is never
    written; its arrays can still be read, and a checkpoint written before is intact."""


class TimeStepWarning(UserWarning):
    """The time step exceeds the recommendation of ``Simulation.suggest_dt``."""


class GeometryWarning(UserWarning):
    """A mesh was repaired: degenerate triangles dropped (the message says how many)."""


def parameter_error(name: str, value: object, reason: str) -> ParameterError:
    """A ParameterError in the engine's format, ``name = value: reason``, with its attributes set."""
    e = ParameterError(f"{name} = {value}: {reason}")
    e.parameter, e.value = name, str(value)
    return e
