//! Changing the state of a simulation from Python: velocities, positions, freezing, external
//! loads and removal of chosen particles (by id or by a mask over the rows), and the sources
//! and sinks that insert and remove particles during the run.

use super::Simulation;
use crate::convert::*;
use crate::error::{param_err, Res};
use dem_core::{Region, Vec3};
use numpy::ndarray::Array1;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The one region given as `box=(lo, hi)`, `cylinder=(base, axis, radius, length)` or
/// `beyond=(point, normal)`.
fn region_of(py: Python<'_>, r#box: Option<&Bound<'_, PyAny>>, cylinder: Option<&Bound<'_, PyAny>>, beyond: Option<&Bound<'_, PyAny>>) -> Res<Region> {
    fn item<'py>(o: &Bound<'py, PyAny>, k: usize, name: &str) -> Res<Bound<'py, PyAny>> {
        o.get_item(k).map_err(|_| param_err(name, o.repr().map(|r| r.to_string()).unwrap_or_default(), "has too few items"))
    }
    let number =
        |o: &Bound<'_, PyAny>, k: usize, name: &str| -> Res<f64> { item(o, k, "cylinder")?.extract().map_err(|_| param_err(name, "?", "must be a number")) };
    Ok(match (r#box, cylinder, beyond) {
        (Some(b), None, None) => Region::Box { lo: vec3(py, &item(b, 0, "box")?, "box lo")?, hi: vec3(py, &item(b, 1, "box")?, "box hi")? },
        (None, Some(c), None) => Region::Cylinder {
            base: vec3(py, &item(c, 0, "cylinder")?, "cylinder base")?,
            axis: vec3(py, &item(c, 1, "cylinder")?, "cylinder axis")?,
            radius: number(c, 2, "cylinder radius")?,
            length: number(c, 3, "cylinder length")?,
        },
        (None, None, Some(p)) => {
            Region::Beyond { point: vec3(py, &item(p, 0, "beyond")?, "beyond point")?, normal: vec3(py, &item(p, 1, "beyond")?, "beyond normal")? }
        }
        _ => return Err(param_err("region", "given", "give exactly one region: box=, cylinder= (or beyond= for a sink)")),
    })
}

#[pymethods]
impl Simulation {
    /// Sets the velocities (m/s) of the particles `ids` (ids, or a boolean mask over the rows);
    /// `velocities` is (len(ids), 3). Refuses an unknown or repeated id, a frozen particle, a
    /// value that is not finite; nothing changes then.
    fn set_velocities(&self, py: Python<'_>, ids: &Bound<'_, PyAny>, velocities: &Bound<'_, PyAny>) -> Res<()> {
        self.write(|this| {
            let ids = this.chosen(py, ids)?;
            let v = rows(py, Some(velocities), "velocities", ids.len())?;
            Ok(this.inner.set_velocities(&ids, &v)?)
        })
    }

    /// Sets the angular velocities (rad/s) of the particles `ids`, as `set_velocities`.
    fn set_angular_velocities(&self, py: Python<'_>, ids: &Bound<'_, PyAny>, angular_velocities: &Bound<'_, PyAny>) -> Res<()> {
        self.write(|this| {
            let ids = this.chosen(py, ids)?;
            let w = rows(py, Some(angular_velocities), "angular_velocities", ids.len())?;
            Ok(this.inner.set_angular_velocities(&ids, &w)?)
        })
    }

    /// Moves the particles `ids` to `positions` (m), refusing a move that leaves one
    /// overlapping a wall or another particle by more than `max_overlap` of the smaller radius
    /// (default: `max_insert_overlap`; inf disables the check).
    #[pyo3(signature = (ids, positions, max_overlap = None))]
    fn set_positions(&self, py: Python<'_>, ids: &Bound<'_, PyAny>, positions: &Bound<'_, PyAny>, max_overlap: Option<f64>) -> Res<()> {
        self.write(|this| {
            let ids = this.chosen(py, ids)?;
            let x = rows(py, Some(positions), "positions", ids.len())?;
            let limit = max_overlap.unwrap_or_else(|| this.inner.max_insert_overlap());
            Ok(this.inner.set_positions(&ids, &x, limit)?)
        })
    }

    /// Freezes (`frozen=True`: held in place at rest, still in contact with the others, as a
    /// rough wall of glued spheres) or frees the particles `ids`.
    #[pyo3(signature = (ids, frozen = true))]
    fn set_frozen(&self, py: Python<'_>, ids: &Bound<'_, PyAny>, frozen: bool) -> Res<()> {
        self.write(|this| {
            let ids = this.chosen(py, ids)?;
            Ok(this.inner.set_frozen(&ids, frozen)?)
        })
    }

    /// Which particles are frozen (N,), a read-only copy.
    #[getter]
    fn frozen<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| {
            let p = this.inner.particles();
            if p.frozen.is_empty() {
                return read_only(Array1::from_elem(p.len(), false).into_pyarray(py).into_any());
            }
            this.rows(py, &p.frozen, |f| f)
        })
    }

    /// Applies `force` (N, rows of 3) and `torque` (N·m) to the particles `ids` from now on,
    /// besides gravity and the contacts; zeros take them off. Their work is in `energy()`.
    #[pyo3(signature = (ids, force = None, torque = None))]
    fn set_external(&self, py: Python<'_>, ids: &Bound<'_, PyAny>, force: Option<&Bound<'_, PyAny>>, torque: Option<&Bound<'_, PyAny>>) -> Res<()> {
        self.write(|this| {
            let ids = this.chosen(py, ids)?;
            let f = rows(py, force, "force", ids.len())?;
            let t = rows(py, torque, "torque", ids.len())?;
            Ok(this.inner.set_external(&ids, &f, &t)?)
        })
    }

    /// Removes the particles `ids` (ids, or a boolean mask over the rows) with their contacts;
    /// the others keep their ids, which are never reused. Returns (count, mass in kg).
    fn remove_particles(&self, py: Python<'_>, ids: &Bound<'_, PyAny>) -> Res<(usize, f64)> {
        self.write(|this| {
            let ids = this.chosen(py, ids)?;
            let r = this.inner.remove_particles(&ids)?;
            Ok((r.count, r.mass))
        })
    }

    /// Particles removed since the simulation began: (count, mass in kg).
    #[getter]
    fn removed(&self) -> Res<(u64, f64)> {
        self.read(|this| Ok(this.inner.removed()))
    }

    /// Adds a sink: every `every` steps the particles whose centres lie in the region are
    /// removed and logged (`sink_log`). Give exactly one region: `box=(lo, hi)`,
    /// `cylinder=(base, axis, radius, length)` or `beyond=(point, normal)` (the side the normal
    /// points to). Returns the sink's index.
    #[pyo3(signature = (r#box = None, cylinder = None, beyond = None, every = 100))]
    fn add_sink(
        &self,
        py: Python<'_>,
        r#box: Option<&Bound<'_, PyAny>>,
        cylinder: Option<&Bound<'_, PyAny>>,
        beyond: Option<&Bound<'_, PyAny>>,
        every: i64,
    ) -> Res<usize> {
        self.write(|this| {
            let region = region_of(py, r#box, cylinder, beyond)?;
            if every < 1 {
                return Err(param_err("every", every, "must be at least 1 step"));
            }
            Ok(this.inner.add_sink(region, every as u64)?)
        })
    }

    /// Adds a source: every `every` steps from `start` to `stop` (s) it inserts the spheres its
    /// rate has made due, at random overlap-free points of the region (`box=(lo, hi)` or
    /// `cylinder=(base, axis, radius, length)`), radii drawn from `radii` with number `weights`
    /// (equal by default), material `material`, velocity `velocity`. Give `rate` (spheres/s) or
    /// `mass_rate` (kg/s). `seed` fixes the draws. Returns the source's index.
    #[pyo3(signature = (radii, material, rate = None, mass_rate = None, r#box = None, cylinder = None, weights = None, velocity = None, every = 100, start = 0.0, stop = f64::INFINITY, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn add_source(
        &self,
        py: Python<'_>,
        radii: &Bound<'_, PyAny>,
        material: i64,
        rate: Option<f64>,
        mass_rate: Option<f64>,
        r#box: Option<&Bound<'_, PyAny>>,
        cylinder: Option<&Bound<'_, PyAny>>,
        weights: Option<&Bound<'_, PyAny>>,
        velocity: Option<&Bound<'_, PyAny>>,
        every: i64,
        start: f64,
        stop: f64,
        seed: u64,
    ) -> Res<usize> {
        self.write(|this| {
            let region = region_of(py, r#box, cylinder, None)?;
            let mat = material_id(material, "material", this.inner.materials().len())?;
            let radius: Vec<f64> = float_array(py, radii, "radii", &[None])?.iter().copied().collect();
            let weight: Vec<f64> = match weights {
                Some(w) if !w.is_none() => float_array(py, w, "weights", &[Some(radius.len())])?.iter().copied().collect(),
                _ => vec![1.0; radius.len()],
            };
            let rate = match (rate, mass_rate) {
                (Some(q), None) => dem_core::Rate::Count(q),
                (None, Some(q)) => dem_core::Rate::Mass(q),
                _ => return Err(param_err("rate", "given", "give exactly one of rate= (spheres/s) or mass_rate= (kg/s)")),
            };
            let v = match velocity {
                Some(v) if !v.is_none() => vec3(py, v, "velocity")?,
                _ => Vec3::zeros(),
            };
            if every < 1 {
                return Err(param_err("every", every, "must be at least 1 step"));
            }
            let sizes = dem_core::SizeDistribution { radius, weight };
            Ok(this.inner.add_source(region, sizes, mat, rate, v, every as u64, (start, stop), seed)?)
        })
    }

    /// What source `k` has inserted: (count, mass in kg).
    fn source_inserted(&self, k: usize) -> Res<(u64, f64)> {
        self.read(|this| Ok(this.inner.source(k)?.inserted))
    }

    /// What sink `k` removed: arrays `time` (s), `count` and `mass` (kg), one entry per removal.
    fn sink_log<'py>(&self, py: Python<'py>, k: usize) -> Res<Bound<'py, PyDict>> {
        self.read(|this| {
            let log = this.inner.sink_log(k)?;
            let d = PyDict::new(py);
            d.set_item("time", Array1::from_iter(log.iter().map(|e| e.time)).into_pyarray(py))?;
            d.set_item("count", Array1::from_iter(log.iter().map(|e| e.count as i64)).into_pyarray(py))?;
            d.set_item("mass", Array1::from_iter(log.iter().map(|e| e.mass)).into_pyarray(py))?;
            Ok(d)
        })
    }
}
