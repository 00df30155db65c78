//! Cohesion models: the model objects, their registry and the JKR closed forms.

use dem_core::contact::cohesion::{Cohesion, Jkr, KEYS};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::{param_err, Res};

/// An adhesion model with its coefficient; build it with `demcal.cohesion.model`.
#[pyclass(module = "demcal._core", frozen)]
pub struct CohesionModel {
    pub(crate) cohesion: Cohesion,
}

/// Each model's key, parameter, unit and meaning.
const REGISTRY: [(&str, &str, &str, &str); 3] = [
    ("sjkr", "energy_density", "J/m³", "LIGGGHTS' cohesionEnergyDensity k: F = k A, A the spheres' intersection area"),
    ("sjkr2", "energy_density", "J/m³", "LIGGGHTS' cohesionEnergyDensity k: F = k A, A = 2π δ (2R*)"),
    ("jkr", "work", "J/m²", "work of adhesion W (2γ for two like surfaces of surface energy γ)"),
];

#[pymethods]
impl CohesionModel {
    /// The model's key (`none`, `sjkr`, `sjkr2`, `jkr`).
    #[getter]
    fn key(&self) -> &'static str {
        self.cohesion.key()
    }

    /// The coefficient, by name.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        match self.cohesion {
            Cohesion::None => {}
            Cohesion::Sjkr { energy_density } | Cohesion::Sjkr2 { energy_density } => d.set_item("energy_density", energy_density)?,
            Cohesion::Jkr { work } => d.set_item("work", work)?,
        }
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> Res<String> {
        let mut parts = vec![format!("'{}'", self.cohesion.key())];
        for (k, v) in self.params(py)?.iter() {
            parts.push(format!("{}={}", k.str()?, v.repr()?));
        }
        Ok(format!("cohesion.model({})", parts.join(", ")))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.downcast::<CohesionModel>().is_ok_and(|o| o.get().cohesion == self.cohesion)
    }
}

/// Builds an adhesion model from its key and a dict of its one parameter.
#[pyfunction]
pub(crate) fn cohesion_model(key: &str, params: &Bound<'_, PyDict>) -> Res<CohesionModel> {
    let wanted = REGISTRY.iter().find(|r| r.0 == key).map(|r| r.1);
    if key != "none" && wanted.is_none() {
        return Err(param_err("cohesion", key, &format!("unknown cohesion model; valid: {}", KEYS.join(", "))));
    }
    let mut value = None;
    for (k, v) in params.iter() {
        let name: String = k.extract()?;
        if Some(name.as_str()) != wanted {
            let allowed = wanted.map_or("no parameters".to_string(), |w| format!("only {w}"));
            return Err(param_err(&name, v.repr()?, &format!("is not a parameter of cohesion '{key}' ({allowed})")));
        }
        value = Some(v.extract::<f64>().map_err(|_| param_err(&name, v.repr().map(|r| r.to_string()).unwrap_or_default(), "must be a number"))?);
    }
    Ok(CohesionModel { cohesion: Cohesion::from_key(key, value)? })
}

/// The registry: for each model its key, parameter name, unit and meaning.
#[pyfunction]
pub(crate) fn cohesion_registry<'py>(py: Python<'py>) -> Res<Vec<Bound<'py, PyDict>>> {
    REGISTRY
        .iter()
        .map(|&(key, name, unit, doc)| {
            let d = PyDict::new(py);
            d.set_item("key", key)?;
            d.set_item("param", name)?;
            d.set_item("unit", unit)?;
            d.set_item("doc", doc)?;
            Ok(d)
        })
        .collect()
}

/// The JKR closed forms of a contact of work of adhesion `work` (J/m²), effective radius
/// `radius` (m) and effective modulus `youngs` (E*, Pa); with `force` (N), also the contact
/// radius and overlap at which a load-controlled contact carries it (`force` ≥ −F_c).
#[pyfunction]
#[pyo3(signature = (work, radius, youngs, force = None))]
pub(crate) fn jkr_closed_forms<'py>(py: Python<'py>, work: f64, radius: f64, youngs: f64, force: Option<f64>) -> Res<Bound<'py, PyDict>> {
    Cohesion::Jkr { work }.check()?;
    for (name, v) in [("radius", radius), ("youngs", youngs)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(param_err(name, v, "must be finite and > 0"));
        }
    }
    let j = Jkr::new(work, radius, youngs);
    let d = PyDict::new(py);
    d.set_item("pull_off_force", j.pull_off_force())?;
    d.set_item("separation", j.separation())?;
    d.set_item("rupture_radius", j.rupture_radius())?;
    d.set_item("touch_radius", j.contact_radius(0.0))?;
    d.set_item("formation_loss", j.formation_loss())?;
    if let Some(f) = force {
        if !(f.is_finite() && f >= -j.pull_off_force()) {
            return Err(param_err("force", f, &format!("must be finite and >= -F_c = {:.6e} N", -j.pull_off_force())));
        }
        let a = j.radius_at_force(f);
        d.set_item("contact_radius", a)?;
        d.set_item("overlap", j.overlap(a))?;
    }
    Ok(d)
}
