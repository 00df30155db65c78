//! The `Simulation` class: the engine's world behind Python methods.

// The Python methods mirror keyword-argument signatures (`add_particles(positions, radii, material, ...)`),
// so they take as many arguments as the Python call has keywords.
#![allow(clippy::too_many_arguments)]

use crate::cohesion::CohesionModel;
use dem_core::contact::Cohesion;
use dem_core::walls::Motion as CoreMotion;
use dem_core::{HookeStiffness, InteractionParams, Material, MaterialId, NewParticle, NormalModel, ParticleId, Partner, RollingSpec, Vec3};
use numpy::ndarray::Array1;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::panic::AssertUnwindSafe;
use std::sync::{Mutex, TryLockError};
use std::time::{Duration, Instant};

use crate::convert::*;
use crate::error::{param_err, Error, Res};
use crate::rolling::RollingModel;
use dem_core::error::try_room;

mod boundaries;
mod editing;

/// A discrete element simulation of spheres. SI units, z up.
///
/// The engine sits behind a lock: a second Python thread that calls a simulation while another
/// steps it is told the simulation is busy (`SimulationBusy`). A Rust panic inside a call (a
/// bug) becomes an `EngineFault`, and the simulation then refuses every further step, change
/// and save, so a broken state is never written (its arrays can still be read).
#[pyclass(module = "demcal._core", frozen)]
pub struct Simulation {
    engine: Mutex<Engine>,
}

/// The engine and, once a panic broke it, what the panic said.
pub(crate) struct Engine {
    inner: dem_core::Simulation,
    fault: Option<String>,
}

/// What a call may do to a simulation after a fault.
#[derive(Clone, Copy, PartialEq)]
enum Access {
    /// Read its arrays and properties (allowed after a fault).
    Read,
    /// Step, change or save it (refused after a fault).
    Write,
}

impl Simulation {
    /// Runs `f` on the engine under the lock, with panics caught (see the class documentation).
    fn with<T>(&self, access: Access, f: impl FnOnce(&mut Engine) -> Res<T>) -> Res<T> {
        let mut guard = match self.engine.try_lock() {
            Ok(g) => g,
            Err(TryLockError::WouldBlock) => return Err(Error::Busy),
            // Panics are caught below, so none poisons the lock; take it anyway.
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
        };
        if access == Access::Write {
            if let Some(why) = &guard.fault {
                return Err(Error::Faulted(why.clone()));
            }
        }
        let engine = &mut *guard;
        match std::panic::catch_unwind(AssertUnwindSafe(|| f(engine))) {
            Ok(r) => r,
            Err(payload) => {
                let why = panic_message(payload.as_ref());
                guard.fault = Some(why.clone());
                Err(Error::Panic(why))
            }
        }
    }

    fn read<T>(&self, f: impl FnOnce(&mut Engine) -> Res<T>) -> Res<T> {
        self.with(Access::Read, f)
    }

    fn write<T>(&self, f: impl FnOnce(&mut Engine) -> Res<T>) -> Res<T> {
        self.with(Access::Write, f)
    }

    /// Wraps an engine simulation, on `threads` threads (None: $DEMCAL_NUM_THREADS, else all cores).
    fn with_threads(mut inner: dem_core::Simulation, threads: Option<i64>) -> Res<Self> {
        inner.set_threads(threads_of(threads)?)?;
        Ok(Simulation { engine: Mutex::new(Engine { inner, fault: None }) })
    }
}

/// The text of a panic's payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// The thread count a caller asked for, checked (None: $DEMCAL_NUM_THREADS, else all cores).
fn threads_of(threads: Option<i64>) -> Res<Option<usize>> {
    Ok(match threads {
        Some(t) if t < 1 => return Err(param_err("threads", t, "must be >= 1 (or None for all cores)")),
        Some(t) => Some(t as usize),
        None => std::env::var("DEMCAL_NUM_THREADS").ok().and_then(|s| s.trim().parse::<usize>().ok()).filter(|&t| t >= 1),
    })
}

impl Engine {
    /// Runs `n` steps with the GIL released, in chunks of about 0.1 s between which Ctrl-C is
    /// checked and `on_chunk(steps_done)` is called.
    fn run_steps(&mut self, py: Python<'_>, n: u64, mut on_chunk: impl FnMut(u64) -> PyResult<()>) -> Res<()> {
        let mut done = 0u64;
        let mut chunk = 16u64;
        while done < n {
            let k = chunk.min(n - done);
            let t0 = Instant::now();
            let inner = &mut self.inner;
            let result = py.allow_threads(|| inner.step_n(k));
            self.emit_warnings(py)?;
            result?;
            done += k;
            on_chunk(k)?;
            py.check_signals()?;
            let elapsed = t0.elapsed();
            if elapsed < Duration::from_millis(50) {
                chunk = (chunk * 2).min(1 << 20);
            } else if elapsed > Duration::from_millis(200) && chunk > 1 {
                chunk /= 2;
            }
        }
        Ok(())
    }

    fn mesh(&mut self, py: Python<'_>, v: &[Vec3], t: &[[u32; 3]], mat: MaterialId, motion: CoreMotion, what: &str, max_overlap: Option<f64>) -> Res<i64> {
        let limit = max_overlap.unwrap_or_else(|| self.inner.max_insert_overlap());
        let (id, report) = self.inner.add_mesh_with_overlap(v, t, mat, motion, what, limit)?;
        if report.dropped_triangles > 0 {
            let cat = py.import("demcal.errors")?.getattr("GeometryWarning")?;
            let msg = format!(
                "{what}: dropped {} degenerate triangle(s) of {}; merged {} duplicate vertices",
                report.dropped_triangles,
                t.len(),
                report.merged_vertices
            );
            py.import("warnings")?.call_method1("warn", (msg, cat, 2))?;
        }
        Ok(id.0 as i64)
    }

    /// The engine's index of each row (rows are in ascending id order: row r is id r until a
    /// particle is removed), or None while the engine keeps them in that order.
    fn row_index(&self) -> Option<Vec<usize>> {
        let ids = &self.inner.particles().id;
        if ids.windows(2).all(|w| w[0] < w[1]) {
            return None;
        }
        if ids.iter().all(|i| (i.0 as usize) < ids.len()) {
            // Ids 0..n, none removed: each row's index found in one pass.
            let mut idx = vec![0usize; ids.len()];
            for (k, i) in ids.iter().enumerate() {
                idx[i.0 as usize] = k;
            }
            return Some(idx);
        }
        let mut idx: Vec<usize> = (0..ids.len()).collect();
        idx.sort_unstable_by_key(|&k| ids[k]);
        Some(idx)
    }

    /// The particles an edit names: an array of ids, or a boolean mask over the rows.
    fn chosen(&self, py: Python<'_>, which: &Bound<'_, PyAny>) -> Res<Vec<ParticleId>> {
        let np = py.import("numpy")?;
        let arr = np.call_method1("asarray", (which,))?;
        let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
        let n = self.inner.particles().len();
        if kind == "b" {
            let mask: Vec<bool> = arr.call_method0("ravel")?.call_method0("tolist")?.extract()?;
            if mask.len() != n {
                return Err(param_err("ids", format!("a mask of {} rows", mask.len()), &format!("a boolean mask needs one row per particle ({n})")));
            }
            let ids = &self.inner.particles().id;
            let rows: Vec<ParticleId> = match self.row_index() {
                None => ids.clone(),
                Some(idx) => idx.iter().map(|&k| ids[k]).collect(),
            };
            return Ok(rows.into_iter().zip(mask).filter(|(_, m)| *m).map(|(i, _)| i).collect());
        }
        if !(kind == "i" || kind == "u") && arr.getattr("size")?.extract::<usize>()? > 0 {
            return Err(param_err("ids", which.repr()?, "must be particle ids (integers) or a boolean mask over the rows"));
        }
        let ids: Vec<i64> = arr.call_method0("ravel")?.call_method0("tolist")?.extract()?;
        ids.iter().map(|&i| if i < 0 { Err(param_err("ids", i, "is not a particle id (ids are >= 0)")) } else { Ok(ParticleId(i as u64)) }).collect()
    }

    /// A per-particle array in row (id) order, read-only (a write to a copy would do nothing:
    /// it raises instead).
    fn rows<'py, T: Copy, U: numpy::Element>(&self, py: Python<'py>, v: &[T], f: impl Fn(T) -> U) -> Res<Bound<'py, PyAny>> {
        let out: Vec<U> = match self.row_index() {
            None => v.iter().map(|&x| f(x)).collect(),
            Some(idx) => idx.iter().map(|&k| f(v[k])).collect(),
        };
        read_only(Array1::from_vec(out).into_pyarray(py).into_any())
    }

    /// A per-particle (N, 3) array in row (id) order, read-only.
    fn rows3<'py>(&self, py: Python<'py>, v: &[Vec3]) -> Res<Bound<'py, PyAny>> {
        read_only(match self.row_index() {
            None => vec3_array(py, v.iter().copied()),
            Some(idx) => vec3_array(py, idx.iter().map(|&k| v[k])),
        })
    }

    fn emit_warnings(&mut self, py: Python<'_>) -> Res<()> {
        let msgs = self.inner.take_warnings();
        if msgs.is_empty() {
            return Ok(());
        }
        let errors = py.import("demcal.errors")?;
        let cat = errors.getattr("TimeStepWarning")?;
        let warnings = py.import("warnings")?;
        for m in msgs {
            warnings.call_method1("warn", (m, &cat, 3))?;
        }
        Ok(())
    }
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (dt, gravity = None, threads = None, periodic = None))]
    fn new(py: Python<'_>, dt: f64, gravity: Option<&Bound<'_, PyAny>>, threads: Option<i64>, periodic: Option<&Bound<'_, PyDict>>) -> Res<Self> {
        let g = match gravity {
            Some(g) => vec3(py, g, "gravity")?,
            None => Vec3::new(0.0, 0.0, -9.81),
        };
        let mut inner = dem_core::Simulation::new(dt, g)?;
        // `periodic={"y": (lo, hi)}`: as `set_periodic` for each axis.
        for (axis, span) in periodic.into_iter().flat_map(|d| d.iter()) {
            let (lo, hi): (f64, f64) = span
                .extract()
                .map_err(|_| param_err("periodic", span.repr().map(|r| r.to_string()).unwrap_or_default(), "each axis takes a span (lo, hi) in m"))?;
            inner.set_periodic(boundaries::axis_of(&axis)?, Some((lo, hi)))?;
        }
        Self::with_threads(inner, threads)
    }

    /// Writes a checkpoint of the whole state (particles, walls and their motion, materials,
    /// interactions, contact histories, time, energy ledger) to `path`, atomically.
    fn save(&self, py: Python<'_>, path: std::path::PathBuf) -> Res<()> {
        self.write(|this| {
            let inner = &this.inner;
            py.allow_threads(|| inner.save(&path)).map_err(Error::from)
        })
    }

    /// A simulation from a checkpoint written by `save`; continuing it gives the same bits as
    /// the run that wrote it. `threads` as in the constructor.
    #[staticmethod]
    #[pyo3(signature = (path, threads = None))]
    fn load(py: Python<'_>, path: std::path::PathBuf, threads: Option<i64>) -> Res<Self> {
        let inner = py.allow_threads(|| dem_core::Simulation::load(&path))?;
        Self::with_threads(inner, threads)
    }

    /// Adds a material; returns its id.
    #[pyo3(signature = (density, youngs_modulus, poisson_ratio))]
    fn add_material(&self, density: f64, youngs_modulus: f64, poisson_ratio: f64) -> Res<i64> {
        self.write(|this| {
            let m = Material::new(density, youngs_modulus, poisson_ratio)?;
            Ok(this.inner.add_material(m).0 as i64)
        })
    }

    /// Sets the contact law between materials `m1` and `m2`.
    #[pyo3(signature = (m1, m2, restitution, sliding_friction, normal = "hertz", no_tension = false, rolling = None, k_n = None, characteristic_velocity = None, cohesion = None))]
    #[allow(clippy::too_many_arguments)]
    fn set_interaction(
        &self,
        m1: i64,
        m2: i64,
        restitution: f64,
        sliding_friction: f64,
        normal: &str,
        no_tension: bool,
        rolling: Option<&Bound<'_, PyAny>>,
        k_n: Option<f64>,
        characteristic_velocity: Option<f64>,
        cohesion: Option<&Bound<'_, PyAny>>,
    ) -> Res<()> {
        self.write(|this| {
            let n = this.inner.materials().len();
            let a = material_id(m1, "m1", n)?;
            let b = material_id(m2, "m2", n)?;
            let normal = match (normal, k_n, characteristic_velocity) {
                ("hertz", None, None) => NormalModel::Hertz,
                ("hertz", _, _) => return Err(param_err("k_n", "given", "k_n and characteristic_velocity apply to normal='hooke' only")),
                ("hooke", Some(k), None) => NormalModel::Hooke(HookeStiffness::Given(k)),
                ("hooke", None, Some(v)) => NormalModel::Hooke(HookeStiffness::FromImpactVelocity(v)),
                ("hooke", _, _) => return Err(param_err("k_n", format!("{k_n:?}"), "normal='hooke' needs exactly one of k_n or characteristic_velocity")),
                (other, _, _) => return Err(param_err("normal", other, "unknown normal model; valid: hertz, hooke")),
            };
            let rolling = match rolling {
                None => RollingSpec::None,
                Some(r) if r.is_none() => RollingSpec::None,
                Some(r) => {
                    if let Ok(m) = r.downcast::<RollingModel>() {
                        m.borrow().spec
                    } else if let Ok(key) = r.extract::<String>() {
                        RollingSpec::from_key(&key)?
                    } else {
                        return Err(param_err("rolling", r.repr()?, "must be None, a key, or demcal.rolling.model(...)"));
                    }
                }
            };
            let cohesion = match cohesion {
                None => Cohesion::None,
                Some(c) if c.is_none() => Cohesion::None,
                Some(c) => match c.downcast::<CohesionModel>() {
                    Ok(m) => m.get().cohesion,
                    Err(_) => return Err(param_err("cohesion", c.repr()?, "must be None or demcal.cohesion.model(...)")),
                },
            };
            let p = InteractionParams::new(restitution, sliding_friction, normal, no_tension, rolling)?.with_cohesion(cohesion)?;
            this.inner.set_interaction(a, b, p).map_err(Error::from)
        })
    }

    /// Adds spheres; returns their ids. Refuses (ParameterError naming the row) a sphere that
    /// overlaps a wall or another sphere by more than `max_overlap` of the smaller radius
    /// (default: the `max_insert_overlap` property, 5 %; `inf` disables the check).
    #[pyo3(signature = (positions, radii, material, velocities = None, angular_velocities = None, max_overlap = None))]
    fn add_particles<'py>(
        &self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        radii: &Bound<'py, PyAny>,
        material: i64,
        velocities: Option<&Bound<'py, PyAny>>,
        angular_velocities: Option<&Bound<'py, PyAny>>,
        max_overlap: Option<f64>,
    ) -> Res<Bound<'py, PyAny>> {
        self.write(|this| {
            let mat = material_id(material, "material", this.inner.materials().len())?;

            let x = float_array(py, positions, "positions", &[None, Some(3)])?;
            let n = x.shape()[0];
            let r = float_array(py, radii, "radii", &[Some(n)])?;
            let v = rows(py, velocities, "velocities", n)?;
            let w = rows(py, angular_velocities, "angular_velocities", n)?;
            let mut new: Vec<NewParticle> = Vec::new();
            try_room(&mut new, n, || format!("{n} particles"))?;
            new.extend((0..n).map(|k| NewParticle {
                position: Vec3::new(x[[k, 0]], x[[k, 1]], x[[k, 2]]),
                radius: r[k],
                velocity: v[k],
                angular_velocity: w[k],
            }));
            let limit = max_overlap.unwrap_or_else(|| this.inner.max_insert_overlap());
            let ids = this.inner.add_particles_with_overlap(&new, mat, limit)?;
            Ok(Array1::from_iter(ids.iter().map(|i| i.0 as i64)).into_pyarray(py).into_any())
        })
    }

    /// Advances `n` steps (GIL released; Ctrl-C stops between chunks).
    #[pyo3(signature = (n = 1))]
    fn step(&self, py: Python<'_>, n: i64) -> Res<()> {
        self.write(|this| {
            if n < 0 {
                return Err(param_err("n", n, "must be >= 0"));
            }
            this.run_steps(py, n as u64, |_| Ok(()))
        })
    }

    /// Runs for `duration` seconds (rounded to whole steps), optionally with a progress bar.
    #[pyo3(signature = (duration, progress = false))]
    fn run(&self, py: Python<'_>, duration: f64, progress: bool) -> Res<()> {
        self.write(|this| {
            let n = this.inner.steps_for(duration)?;
            if !progress {
                return this.run_steps(py, n, |_| Ok(()));
            }
            let kwargs = PyDict::new(py);
            kwargs.set_item("total", n)?;
            kwargs.set_item("unit", "step")?;
            kwargs.set_item("desc", "demcal")?;
            let bar = py.import("tqdm")?.getattr("tqdm")?.call((), Some(&kwargs))?;
            let result = this.run_steps(py, n, |k| bar.call_method1("update", (k,)).map(|_| ()));
            bar.call_method0("close")?;
            result
        })
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> Res<f64> {
        self.read(|this| Ok(this.inner.time()))
    }
    /// Time step, s.
    #[getter]
    fn dt(&self) -> Res<f64> {
        self.read(|this| Ok(this.inner.dt()))
    }
    /// Steps completed.
    #[getter]
    fn steps(&self) -> Res<u64> {
        self.read(|this| Ok(this.inner.steps()))
    }
    /// Gravity, m/s².
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyTuple>> {
        self.read(|this| {
            let g = this.inner.gravity();
            Ok(PyTuple::new(py, [g.x, g.y, g.z])?)
        })
    }
    /// Number of particles.
    #[getter]
    fn n_particles(&self) -> Res<usize> {
        self.read(|this| Ok(this.inner.particles().len()))
    }
    /// Number of threads the engine's force loops use.
    #[getter]
    fn threads(&self) -> Res<usize> {
        self.read(|this| Ok(this.inner.threads()))
    }
    /// Number of walls.
    #[getter]
    fn n_walls(&self) -> Res<usize> {
        self.read(|this| Ok(this.inner.walls().len()))
    }
    /// Active contacts (particle pairs and wall contacts) of the last force evaluation.
    #[getter]
    fn n_contacts(&self) -> Res<usize> {
        self.read(|this| Ok(this.inner.n_contacts()))
    }
    /// Times the Verlet neighbour list has been built.
    #[getter]
    fn neighbor_builds(&self) -> Res<u64> {
        self.read(|this| Ok(this.inner.neighbor_builds()))
    }
    /// Bytes the engine holds for particles, neighbour list and contacts (wall meshes excluded);
    /// `by_part=True` gives a dict of the parts instead.
    #[pyo3(signature = (by_part = false))]
    fn memory_bytes<'py>(&self, py: Python<'py>, by_part: bool) -> Res<Bound<'py, PyAny>> {
        self.read(|this| {
            if !by_part {
                return Ok(this.inner.memory_bytes().into_pyobject(py)?.into_any());
            }
            let d = PyDict::new(py);
            for (k, v) in this.inner.memory_report() {
                d.set_item(k, v)?;
            }
            Ok(d.into_any())
        })
    }
    /// Wall-clock seconds spent in each phase of the step so far, like LAMMPS' breakdown:
    /// {"steps", "neighbor", "pairs", "walls", "reduce", "integrate", "other", "total"}.
    /// `reset=True` restarts the clocks after reading them.
    #[pyo3(signature = (reset = false))]
    fn timings<'py>(&self, py: Python<'py>, reset: bool) -> Res<Bound<'py, PyDict>> {
        self.write(|this| {
            let t = this.inner.timings();
            if reset {
                this.inner.reset_timings();
            }
            let d = PyDict::new(py);
            d.set_item("steps", t.steps)?;
            for (k, v) in [
                ("neighbor", t.neighbor),
                ("pairs", t.pairs),
                ("walls", t.walls),
                ("reduce", t.reduce),
                ("integrate", t.integrate),
                ("other", t.other),
                ("total", t.total()),
            ] {
                d.set_item(k, v)?;
            }
            Ok(d)
        })
    }
    /// Stable particle ids (a read-only copy): 0, 1, 2, ... in the order the particles were added
    /// (with gaps where some were removed: ids are never reused), which is the row order of every
    /// per-particle array (the engine may keep them in another order).
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows(py, &this.inner.particles().id, |i| i.0 as i64))
    }
    /// Positions (N, 3), m (a read-only copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows3(py, &this.inner.particles().state.position))
    }
    /// Velocities (N, 3), m/s (a read-only copy).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows3(py, &this.inner.particles().state.velocity))
    }
    /// Angular velocities (N, 3), rad/s (a read-only copy).
    #[getter]
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows3(py, &this.inner.particles().state.angular_velocity))
    }
    /// Total forces (contacts + gravity) of the last evaluation (N, 3), N (a read-only copy).
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows3(py, &this.inner.particles().state.force))
    }
    /// Radii (N,), m (a read-only copy).
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows(py, &this.inner.particles().radius, |r| r))
    }
    /// Masses (N,), kg (a read-only copy).
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows(py, &this.inner.particles().mass, |m| m))
    }
    /// Material id of each particle (N,) (a read-only copy).
    #[getter]
    fn materials<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows(py, &this.inner.particles().material, |m| m.0 as i64))
    }

    /// Steps between spatial re-orderings of the particles in memory (0: never; default 1000;
    /// beds under 2048 particles are never re-ordered). Rows of every array stay in id order.
    #[getter]
    fn sort_every(&self) -> Res<u64> {
        self.read(|this| Ok(this.inner.sort_every()))
    }

    #[setter]
    fn set_sort_every(&self, steps: u64) -> Res<()> {
        self.write(|this| {
            this.inner.set_sort_every(steps);
            Ok(())
        })
    }

    /// The neighbour list's skin as a fraction of the smallest radius (default 0.2). Larger: fewer
    /// list rebuilds, more candidate pairs per step (beds of a wide size range may gain). The
    /// physics does not depend on it.
    #[getter]
    fn skin(&self) -> Res<f64> {
        self.read(|this| Ok(this.inner.skin()))
    }

    #[setter]
    fn set_skin(&self, fraction: f64) -> Res<()> {
        self.write(|this| this.inner.set_skin(fraction).map_err(Error::from))
    }

    /// Steps of travel each particle's share of the skin covers at its speed when the list is
    /// built (None, the default: every share is half the skin). A fast stream then does not force
    /// a rebuild every few steps; a resting bed is unchanged. The physics does not depend on it,
    /// the last bits do (the contacts' order).
    #[getter]
    fn skin_steps(&self) -> Res<Option<u32>> {
        self.read(|this| Ok(this.inner.skin_steps()))
    }

    #[setter]
    fn set_skin_steps(&self, steps: Option<i64>) -> Res<()> {
        let steps = match steps {
            None => None,
            Some(k) => {
                Some(u32::try_from(k).map_err(|_| Error::from(dem_core::DemError::param("skin_steps", k, "must be a number of steps in 1..=10000, or None")))?)
            }
        };
        self.write(|this| this.inner.set_skin_steps(steps).map_err(Error::from))
    }

    /// Largest overlap a new sphere may have with a wall or another sphere, as a fraction of the
    /// smaller radius (default 0.05; `inf` disables the check).
    #[getter]
    fn max_insert_overlap(&self) -> Res<f64> {
        self.read(|this| Ok(this.inner.max_insert_overlap()))
    }

    #[setter]
    fn set_max_insert_overlap(&self, fraction: f64) -> Res<()> {
        self.write(|this| this.inner.set_max_insert_overlap(fraction).map_err(Error::from))
    }

    /// Whether each particle-pair contact's forces are kept for `contacts()` (default True).
    /// False skips writing them (about 70 B per contact and step): `contacts()` then gives NaN
    /// forces and torques for particle pairs (overlaps, normals and wall contacts as ever), and
    /// the run's results are the same bits. Turning it back on takes effect from the next step.
    #[getter]
    fn keep_pair_forces(&self) -> Res<bool> {
        self.read(|this| Ok(this.inner.keeps_pair_forces()))
    }

    #[setter]
    fn set_keep_pair_forces(&self, keep: bool) -> Res<()> {
        self.write(|this| {
            this.inner.set_keep_pair_forces(keep);
            Ok(())
        })
    }

    /// Whether the energy ledger is kept (set True before the run: it resets the ledger).
    #[getter]
    fn track_energy(&self) -> Res<bool> {
        self.read(|this| Ok(this.inner.energy_tracking()))
    }

    #[setter]
    fn set_track_energy(&self, on: bool) -> Res<()> {
        self.write(|this| {
            this.inner.set_energy_tracking(on);
            Ok(())
        })
    }

    /// Every term of the energy balance, J: kinetic (translational, rotational), gravitational
    /// potential, elastic energy in the contacts (normal, tangential, rolling), work done by
    /// moving walls and by external forces, energy dissipated since tracking began (normal
    /// damping, tangential damping, sliding friction, rolling resistance, adhesion hysteresis),
    /// and `total` = K + V + U + D − W, constant in a closed system (nothing removed). Needs
    /// `track_energy = True`.
    fn energy<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        self.write(|this| {
            if !this.inner.energy_tracking() {
                return Err(param_err("track_energy", "False", "energy tracking is off: set sim.track_energy = True before the run"));
            }
            let e = this.inner.energy()?;
            let l = &e.ledger;
            let d = PyDict::new(py);
            for (k, v) in [
                ("kinetic_translational", e.kinetic_translational),
                ("kinetic_rotational", e.kinetic_rotational),
                ("potential_gravity", e.potential_gravity),
                ("elastic_normal", l.elastic_normal),
                ("elastic_tangential", l.elastic_tangential),
                ("elastic_rolling", l.elastic_rolling),
                ("wall_work", l.wall_work),
                ("dissipated_normal_damping", l.normal_damping),
                ("dissipated_tangential_damping", l.tangential_damping),
                ("dissipated_friction", l.friction),
                ("dissipated_rolling", l.rolling),
                ("dissipated_adhesion", l.adhesion),
                ("external_work", l.external_work),
                ("dissipated", e.dissipated()),
                ("total", e.total()),
            ] {
                d.set_item(k, v)?;
            }
            Ok(d)
        })
    }

    /// (translational, rotational) kinetic energy, J.
    fn kinetic_energy(&self) -> Res<(f64, f64)> {
        self.read(|this| Ok(this.inner.particles().kinetic_energy()))
    }

    /// Active contacts of the last force evaluation as equal-length arrays. `j` is a particle id,
    /// or −1 − wall id for walls. Forces act on particle `i` (NaN for particle pairs while
    /// `keep_pair_forces` is False).
    fn contacts<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        self.read(|this| {
            let c = this.inner.contacts();
            let d = PyDict::new(py);
            d.set_item("i", Array1::from_iter(c.iter().map(|c| c.i.0 as i64)).into_pyarray(py))?;
            let j = c.iter().map(|c| match c.j {
                Partner::Particle(p) => p.0 as i64,
                Partner::Wall(w, _) => -1 - w.0 as i64,
            });
            d.set_item("j", Array1::from_iter(j).into_pyarray(py))?;
            d.set_item("overlap", Array1::from_iter(c.iter().map(|c| c.overlap)).into_pyarray(py))?;
            d.set_item("normal", vec3_array(py, c.iter().map(|c| c.normal)))?;
            d.set_item("point", vec3_array(py, c.iter().map(|c| c.point)))?;
            d.set_item("normal_force", vec3_array(py, c.iter().map(|c| c.forces.normal_force)))?;
            d.set_item("tangential_force", vec3_array(py, c.iter().map(|c| c.forces.tangential_force)))?;
            d.set_item("rolling_torque_i", vec3_array(py, c.iter().map(|c| c.forces.rolling_torque_i)))?;
            d.set_item("rolling_torque_j", vec3_array(py, c.iter().map(|c| c.forces.rolling_torque_j)))?;
            Ok(d)
        })
    }

    /// Time-step criteria for an impact at `v_impact` m/s, and the recommended step.
    fn suggest_dt<'py>(&self, py: Python<'py>, v_impact: f64) -> Res<Bound<'py, PyDict>> {
        self.read(|this| {
            let s = this.inner.suggest_dt(v_impact)?;
            let d = PyDict::new(py);
            d.set_item("rayleigh_time", s.rayleigh_time)?;
            d.set_item("hertz_time", s.hertz_time)?;
            d.set_item("impact_velocity", s.impact_velocity)?;
            d.set_item("recommended", s.recommended)?;
            d.set_item("rolling_time", s.rolling_time)?;
            d.set_item("limited_by", s.limited_by)?;
            d.set_item("dt", this.inner.dt())?;
            d.set_item("warning", s.warning(this.inner.dt()))?;
            Ok(d)
        })
    }

    /// Test hook of the panic guard: panics inside the engine lock, as a bug would. After it,
    /// the simulation is faulted (see the class documentation). Not for use outside tests.
    fn _inject_fault(&self) -> Res<()> {
        self.write(|_| panic!("a fault injected by Simulation._inject_fault"))
    }

    fn __repr__(&self) -> Res<String> {
        self.read(|this| {
            Ok({
                format!(
                    "Simulation(dt={:e}, n_particles={}, n_walls={}, time={})",
                    this.inner.dt(),
                    this.inner.particles().len(),
                    this.inner.walls().len(),
                    this.inner.time()
                )
            })
        })
    }
}
