//! Rolling-resistance models: the registry and the model objects.

use dem_core::contact::rolling::{ParamValue, REGISTRY};
use dem_core::RollingSpec;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::{param_err, Res};

/// A rolling-resistance model with its coefficients; build it with `demcal.rolling.model`.
#[pyclass(module = "demcal._core", frozen)]
pub struct RollingModel {
    pub(crate) spec: RollingSpec,
}

#[pymethods]
impl RollingModel {
    /// The model's key (`none`, `A`, `B`, `C`, `C-modified`, `D`, `E`, `F`).
    #[getter]
    fn key(&self) -> &'static str {
        self.spec.key()
    }

    /// The coefficients, with defaults filled in.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        use dem_core::contact::rolling::MuUnit;
        use dem_core::contact::rolling::RollingStiffness;
        let d = PyDict::new(py);
        let unit = |u: MuUnit| MuUnit::keys(self.spec.key())[usize::from(u == MuUnit::Length)];
        match &self.spec {
            RollingSpec::None => {}
            RollingSpec::A(p) | RollingSpec::B(p) | RollingSpec::D(p) => {
                d.set_item("mu_r", p.mu_r)?;
                d.set_item("mu_r_unit", unit(p.unit))?;
            }
            RollingSpec::C(p) | RollingSpec::CModified(p) => {
                d.set_item("mu_r", p.mu_r)?;
                d.set_item("eta_r", p.eta_r)?;
                let rule = match p.stiffness {
                    RollingStiffness::Seed => "seed",
                    RollingStiffness::Ai2011 => "ai2011",
                    RollingStiffness::Iwashita => "iwashita",
                };
                if p.stiffness == RollingStiffness::Seed {
                    d.set_item("j_n", p.j_n)?;
                }
                d.set_item("stiffness", rule)?;
                d.set_item("mu_r_unit", unit(p.unit))?;
            }
            RollingSpec::E(p) => {
                d.set_item("mu_r", p.mu_r)?;
                d.set_item("k_roll", p.k_roll)?;
                d.set_item("mu_r_unit", unit(p.unit))?;
            }
            RollingSpec::F(p) => {
                d.set_item("mu_r", p.mu_r)?;
                d.set_item("k_roll", p.k_roll)?;
                d.set_item("gamma_roll", p.gamma_roll)?;
                d.set_item("eta_r", p.eta_r)?;
                d.set_item("mu_r_unit", unit(p.unit))?;
            }
        }
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> Res<String> {
        let params = self.params(py)?;
        let mut parts = vec![format!("'{}'", self.spec.key())];
        for (k, v) in params.iter() {
            parts.push(format!("{}={}", k.str()?, v.repr()?));
        }
        Ok(format!("rolling.model({})", parts.join(", ")))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.downcast::<RollingModel>().is_ok_and(|o| o.get().spec == self.spec)
    }
}

/// Builds a rolling model from its key and a dict of parameters (numbers, or a text for
/// `stiffness` and `mu_r_unit`).
#[pyfunction]
pub(crate) fn rolling_model(key: &str, params: &Bound<'_, PyDict>) -> Res<RollingModel> {
    let mut given = Vec::new();
    for (k, v) in params.iter() {
        let name: String = k.extract()?;
        let value = if let Ok(t) = v.extract::<String>() {
            ParamValue::Text(t)
        } else if let Ok(x) = v.extract::<f64>() {
            ParamValue::Number(x)
        } else if v.is_none() {
            continue;
        } else {
            return Err(param_err(&name, v.repr()?, "must be a number (or a text for stiffness and mu_r_unit)"));
        };
        given.push((name, value));
    }
    let spec = RollingSpec::build(key, &given)?;
    Ok(RollingModel { spec })
}

/// The registry: for each model its key, group and parameters (name, unit, default, doc).
#[pyfunction]
pub(crate) fn rolling_registry<'py>(py: Python<'py>) -> Res<Vec<Bound<'py, PyDict>>> {
    REGISTRY
        .iter()
        .map(|m| {
            let d = PyDict::new(py);
            d.set_item("key", m.key)?;
            d.set_item("group", m.group)?;
            let params: Res<Vec<Bound<'py, PyDict>>> = m
                .params
                .iter()
                .map(|p| {
                    let q = PyDict::new(py);
                    q.set_item("name", p.name)?;
                    q.set_item("unit", p.unit)?;
                    q.set_item("default", p.default)?;
                    q.set_item("doc", p.doc)?;
                    Ok(q)
                })
                .collect();
            d.set_item("params", params?)?;
            Ok(d)
        })
        .collect()
}
