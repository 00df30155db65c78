//! The bindings' error: an engine error or a Python one. Every function returns [`Res`], so `?`
//! converts both; the engine's errors become the exceptions of `demcal.errors` (imported once)
//! with their fields as attributes.

use dem_core::DemError;
use pyo3::prelude::*;

pyo3::import_exception!(demcal.errors, ParameterError);
pyo3::import_exception!(demcal.errors, GeometryError);
pyo3::import_exception!(demcal.errors, SimulationDiverged);
pyo3::import_exception!(demcal.errors, CheckpointError);
pyo3::import_exception!(demcal.errors, SimulationBusy);
pyo3::import_exception!(demcal.errors, EngineFault);

/// An engine error, or a Python exception already raised.
#[derive(Debug)]
pub enum Error {
    /// From dem-core.
    Dem(DemError),
    /// From Python (a conversion, a callback).
    Py(PyErr),
    /// Another thread is using the simulation.
    Busy,
    /// A panic in the engine during this call (its message); the simulation is now faulted.
    Panic(String),
    /// The simulation was faulted by an earlier panic (its message).
    Faulted(String),
}

/// The result of every binding.
pub type Res<T> = Result<T, Error>;

impl From<DemError> for Error {
    fn from(e: DemError) -> Self {
        Error::Dem(e)
    }
}

impl From<std::convert::Infallible> for Error {
    fn from(e: std::convert::Infallible) -> Self {
        match e {}
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Py(e)
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Py(e) => e,
            Error::Busy => SimulationBusy::new_err(
                "the simulation is busy: another thread is stepping or using it; wait for that call to return (one simulation runs one call at a time)",
            ),
            Error::Panic(why) => EngineFault::new_err(format!(
                "internal error in the engine (a bug; please report it): {why}. The simulation refuses further steps, changes and saves; \
                 its arrays can still be read, and the last checkpoint written before is intact"
            )),
            Error::Faulted(why) => EngineFault::new_err(format!(
                "the simulation was stopped by an internal error in the engine ({why}): it refuses further steps, changes and saves; \
                 load the last checkpoint to go on"
            )),
            Error::Dem(e) => Python::with_gil(|py| exception(py, e).unwrap_or_else(|err| err)),
        }
    }
}

/// The `demcal.errors` exception of an engine error, its fields set as attributes.
fn exception(py: Python<'_>, e: DemError) -> PyResult<PyErr> {
    let msg = e.to_string();
    let err = match &e {
        DemError::Parameter { name, value, .. } => {
            let err = ParameterError::new_err(msg);
            let v = err.value(py);
            v.setattr("parameter", name)?;
            v.setattr("value", value)?;
            err
        }
        DemError::Geometry { what, .. } => {
            let err = GeometryError::new_err(msg);
            err.value(py).setattr("source", what)?;
            err
        }
        DemError::Diverged { step, time, particle, quantity } => {
            let err = SimulationDiverged::new_err(msg);
            let v = err.value(py);
            v.setattr("step", step)?;
            v.setattr("time", time)?;
            v.setattr("particle", particle)?;
            v.setattr("quantity", quantity)?;
            err
        }
        DemError::Checkpoint { path, .. } => {
            let err = CheckpointError::new_err(msg);
            err.value(py).setattr("path", path)?;
            err
        }
        DemError::Memory { .. } => pyo3::exceptions::PyMemoryError::new_err(msg),
    };
    Ok(err)
}

/// A bad argument: `name` had `value`, and `reason` says what is allowed.
pub fn param_err(name: &str, value: impl std::fmt::Display, reason: &str) -> Error {
    Error::Dem(DemError::param(name, value, reason))
}
