//! Python bindings of dem-core: argument conversion and error mapping only, no physics.
//!
//! The compiled module is `demcal._core`; the `demcal` package re-exports it. Engine errors map
//! onto the exception tree of `demcal.errors` in [`error`], the one place that does so.
//!
//! | file | what |
//! |---|---|
//! | [`error`] | the error type every function returns, and its Python exceptions |
//! | [`convert`] | arrays and ids from Python, arrays to Python |
//! | [`simulation`] | the `Simulation` class |
//! | [`motion`] | `Translate`, `Rotate` |
//! | [`rolling`] | rolling models and their registry |
//! | [`cohesion`] | adhesion models, their registry, the JKR closed forms |
//! | [`packing`] | geometric packings (sequential deposition) |
//! | [`stl`] | STL files |

mod cohesion;
mod convert;
mod error;
mod motion;
mod packing;
mod rolling;
mod simulation;
mod stl;

use pyo3::prelude::*;

/// The compiled core of demcal.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<rolling::RollingModel>()?;
    m.add_class::<cohesion::CohesionModel>()?;
    m.add_function(wrap_pyfunction!(cohesion::cohesion_model, m)?)?;
    m.add_function(wrap_pyfunction!(cohesion::cohesion_registry, m)?)?;
    m.add_function(wrap_pyfunction!(cohesion::jkr_closed_forms, m)?)?;
    m.add_class::<motion::Translate>()?;
    m.add_class::<motion::Rotate>()?;
    m.add_function(wrap_pyfunction!(packing::deposit, m)?)?;
    m.add_function(wrap_pyfunction!(stl::read_stl, m)?)?;
    m.add_function(wrap_pyfunction!(stl::write_stl, m)?)?;
    m.add_function(wrap_pyfunction!(rolling::rolling_model, m)?)?;
    m.add_function(wrap_pyfunction!(rolling::rolling_registry, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
