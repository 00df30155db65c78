//! One error type for the whole engine.
//!
//! Every variant names what went wrong in words a user can act on: the parameter and its value,
//! or the step and particle where a run diverged. The Python bindings map this enum onto the
//! `demcal.DemError` exception tree in one place.

use thiserror::Error;

/// Errors raised by the engine.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DemError {
    /// A parameter has a value outside its valid range. The simulation is left unchanged.
    #[error("{name} = {value}: {reason}")]
    Parameter {
        /// Name of the parameter as the user typed it (e.g. `radius`, `restitution`).
        name: String,
        /// The offending value, formatted.
        value: String,
        /// What the valid range is.
        reason: String,
    },
    /// Wall geometry is unusable (a missing or corrupt file, a mesh without triangles, ...).
    #[error("{what}: {reason}")]
    Geometry {
        /// The file or argument at fault.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The state became non-finite (or otherwise unphysical) during a step. The simulation keeps
    /// the last good state: the one at the start of the failing step.
    #[error("simulation diverged at step {step} (t = {time} s): particle {particle} has non-finite {quantity}; the state before this step is kept")]
    Diverged {
        /// Index of the failing step (the number of steps completed before it).
        step: u64,
        /// Simulated time at the start of the failing step, in s.
        time: f64,
        /// Stable id of the first offending particle.
        particle: u64,
        /// Which quantity went bad (`position`, `velocity`, `angular velocity`).
        quantity: String,
    },
    /// A checkpoint could not be written or read.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// Memory for `what` could not be had. Nothing was changed.
    #[error("out of memory: {what} needs {bytes} more bytes than the system would give; nothing was changed")]
    Memory {
        /// What the memory was for (e.g. `100000000 particles`).
        what: String,
        /// The size of the refused allocation, bytes.
        bytes: usize,
    },
}

/// Room for `extra` more elements in `v`, or a [`DemError::Memory`] naming `what` (instead of
/// the abort a failed allocation would be).
pub fn try_room<T>(v: &mut Vec<T>, extra: usize, what: impl FnOnce() -> String) -> Result<()> {
    v.try_reserve_exact(extra).map_err(|_| DemError::Memory { what: what(), bytes: extra.saturating_mul(std::mem::size_of::<T>()) })
}

impl DemError {
    /// Shorthand for a [`DemError::Parameter`].
    pub fn param(name: impl Into<String>, value: impl std::fmt::Display, reason: impl Into<String>) -> Self {
        DemError::Parameter { name: name.into(), value: value.to_string(), reason: reason.into() }
    }
}

impl DemError {
    /// Shorthand for a [`DemError::Geometry`].
    pub fn geometry(what: impl Into<String>, reason: impl Into<String>) -> Self {
        DemError::Geometry { what: what.into(), reason: reason.into() }
    }
}

/// Result type of the engine.
pub type Result<T> = std::result::Result<T, DemError>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DemError::param(name, value, "must be finite and > 0"))
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn non_negative(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(DemError::param(name, value, "must be finite and >= 0"))
    }
}
