//! Prescribed wall motions: `Translate`, `Rotate` and the `motion=` argument.

use dem_core::walls::{Motion as CoreMotion, Rotate as CoreRotate, Translate as CoreTranslate};
use pyo3::prelude::*;

use crate::convert::vec3;
use crate::error::{param_err, Res};

/// `motion=`: None, one Translate/Rotate, or a sequence of them.
pub(crate) fn motion_of(obj: Option<&Bound<'_, PyAny>>) -> Res<CoreMotion> {
    let mut m = CoreMotion::default();
    let Some(obj) = obj else { return Ok(m) };
    if obj.is_none() {
        return Ok(m);
    }
    let items: Vec<Bound<'_, PyAny>> = if obj.downcast::<Translate>().is_ok() || obj.downcast::<Rotate>().is_ok() {
        vec![obj.clone()]
    } else {
        obj.try_iter().map_err(|_| param_err("motion", "?", "must be None, a motion, or a list of motions"))?.collect::<PyResult<_>>()?
    };
    for it in items {
        if let Ok(t) = it.downcast::<Translate>() {
            m.translations.push(t.get().inner);
        } else if let Ok(r) = it.downcast::<Rotate>() {
            m.rotations.push(r.get().inner);
        } else {
            return Err(param_err("motion", it.repr()?, "must be demcal.motion.Translate or demcal.motion.Rotate"));
        }
    }
    Ok(m)
}

/// Translation of a wall at `velocity` (m/s) during [start, stop) s.
#[pyclass(module = "demcal._core", frozen)]
pub struct Translate {
    pub(crate) inner: CoreTranslate,
}

#[pymethods]
impl Translate {
    #[new]
    #[pyo3(signature = (velocity, start = 0.0, stop = f64::INFINITY))]
    fn new(py: Python<'_>, velocity: &Bound<'_, PyAny>, start: f64, stop: f64) -> Res<Self> {
        Ok(Translate { inner: CoreTranslate::new(vec3(py, velocity, "velocity")?, start, stop)? })
    }
    fn __repr__(&self) -> String {
        let v = self.inner.velocity;
        format!("Translate(velocity=({}, {}, {}), start={}, stop={})", v.x, v.y, v.z, self.inner.start, self.inner.stop)
    }
}

/// Rotation of a wall at `omega` rad/s about `axis` through `axis_point` during [start, stop) s.
#[pyclass(module = "demcal._core", frozen)]
pub struct Rotate {
    pub(crate) inner: CoreRotate,
}

#[pymethods]
impl Rotate {
    #[new]
    #[pyo3(signature = (axis_point, axis, omega, start = 0.0, stop = f64::INFINITY))]
    fn new(py: Python<'_>, axis_point: &Bound<'_, PyAny>, axis: &Bound<'_, PyAny>, omega: f64, start: f64, stop: f64) -> Res<Self> {
        let r = CoreRotate::new(vec3(py, axis_point, "axis_point")?, vec3(py, axis, "axis")?, omega, start, stop)?;
        Ok(Rotate { inner: r })
    }
    fn __repr__(&self) -> String {
        let (p, a) = (self.inner.point, self.inner.axis);
        format!(
            "Rotate(axis_point=({}, {}, {}), axis=({}, {}, {}), omega={}, start={}, stop={})",
            p.x, p.y, p.z, a.x, a.y, a.z, self.inner.omega, self.inner.start, self.inner.stop
        )
    }
}
