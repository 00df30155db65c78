//! Python bindings of dem-core: argument conversion and error mapping only, no physics.
//!
//! The compiled module is `demcal._core`; the `demcal` package re-exports it. Engine errors map
//! onto the exception tree of `demcal.errors` in [`to_py_err`], the one place that does so.

// The Python methods mirror keyword-argument signatures (`add_particles(positions, radii, material, ...)`),
// so they take as many arguments as the Python call has keywords.
#![allow(clippy::too_many_arguments)]

use dem_core::contact::rolling::{ParamValue, REGISTRY};
use dem_core::walls::{stl, Motion as CoreMotion, Rotate as CoreRotate, Translate as CoreTranslate};
use dem_core::{
    AabbBox, DemError, HookeStiffness, InteractionParams, Material, MaterialId, NewParticle, NormalModel, Partner, Plane, RollingSpec, Vec3, WallId,
};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::time::{Duration, Instant};

/// Maps an engine error onto `demcal.errors` (ParameterError, SimulationDiverged).
fn to_py_err(py: Python<'_>, e: DemError) -> PyErr {
    let make = || -> PyResult<PyErr> {
        let errors = py.import("demcal.errors")?;
        let msg = e.to_string();
        let exc = match &e {
            DemError::Parameter { name, value, .. } => {
                let exc = errors.getattr("ParameterError")?.call1((msg,))?;
                exc.setattr("parameter", name)?;
                exc.setattr("value", value)?;
                exc
            }
            DemError::Geometry { what, .. } => {
                let exc = errors.getattr("GeometryError")?.call1((msg,))?;
                exc.setattr("source", what)?;
                exc
            }
            DemError::Diverged { step, time, particle, quantity } => {
                let exc = errors.getattr("SimulationDiverged")?.call1((msg,))?;
                exc.setattr("step", step)?;
                exc.setattr("time", time)?;
                exc.setattr("particle", particle)?;
                exc.setattr("quantity", quantity)?;
                exc
            }
            DemError::Checkpoint { path, .. } => {
                let exc = errors.getattr("CheckpointError")?.call1((msg,))?;
                exc.setattr("path", path)?;
                exc
            }
        };
        Ok(PyErr::from_value(exc))
    };
    make().unwrap_or_else(|err| err)
}

fn param_err(py: Python<'_>, name: &str, value: impl std::fmt::Display, reason: &str) -> PyErr {
    to_py_err(py, DemError::param(name, value, reason))
}

/// `obj` as an owned float64 array, via `numpy.asarray`, with its shape checked against `shape`
/// (`None` = any length). Errors name the argument.
fn float_array(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, shape: &[Option<usize>]) -> PyResult<numpy::ndarray::ArrayD<f64>> {
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (obj,)).and_then(|a| a.call_method1("astype", ("float64",)));
    let arr = match arr {
        Ok(a) => a,
        Err(_) => return Err(param_err(py, name, obj.repr()?, "must be convertible to a float array")),
    };
    let arr = arr.downcast_into::<PyArrayDyn<f64>>().map_err(|_| param_err(py, name, "?", "must be a float array"))?;
    let a = arr.readonly().as_array().to_owned();
    let ok = a.ndim() == shape.len() && a.shape().iter().zip(shape).all(|(&got, want)| want.is_none_or(|w| w == got));
    if !ok {
        let want: Vec<String> = shape.iter().map(|s| s.map_or("N".to_string(), |v| v.to_string())).collect();
        return Err(param_err(py, name, format!("array of shape {:?}", a.shape()), &format!("must have shape ({})", want.join(", "))));
    }
    Ok(a)
}

fn vec3(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    let a = float_array(py, obj, name, &[Some(3)])?;
    Ok(Vec3::new(a[0], a[1], a[2]))
}

fn rows(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str, n: usize) -> PyResult<Vec<Vec3>> {
    match obj {
        None => Ok(vec![Vec3::zeros(); n]),
        Some(o) if o.is_none() => Ok(vec![Vec3::zeros(); n]),
        Some(o) => {
            let a = float_array(py, o, name, &[Some(n), Some(3)])?;
            Ok(a.outer_iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect())
        }
    }
}

/// `motion=`: None, one Translate/Rotate, or a sequence of them.
fn motion_of(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>) -> PyResult<CoreMotion> {
    let mut m = CoreMotion::default();
    let Some(obj) = obj else { return Ok(m) };
    if obj.is_none() {
        return Ok(m);
    }
    let items: Vec<Bound<'_, PyAny>> = if obj.downcast::<Translate>().is_ok() || obj.downcast::<Rotate>().is_ok() {
        vec![obj.clone()]
    } else {
        obj.try_iter().map_err(|_| param_err(py, "motion", "?", "must be None, a motion, or a list of motions"))?.collect::<PyResult<_>>()?
    };
    for it in items {
        if let Ok(t) = it.downcast::<Translate>() {
            m.translations.push(t.get().inner);
        } else if let Ok(r) = it.downcast::<Rotate>() {
            m.rotations.push(r.get().inner);
        } else {
            return Err(param_err(py, "motion", it.repr()?, "must be demcal.motion.Translate or demcal.motion.Rotate"));
        }
    }
    Ok(m)
}

fn wall_id(py: Python<'_>, id: i64, n: usize) -> PyResult<WallId> {
    if id < 0 || id as usize >= n {
        return Err(param_err(py, "wall_id", id, &format!("unknown wall (have {n})")));
    }
    Ok(WallId(id as u32))
}

fn vec3s_of(a: &numpy::ndarray::ArrayD<f64>) -> Vec<Vec3> {
    a.outer_iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect()
}

fn triangles_of(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[u32; 3]>> {
    let a = float_array(py, obj, "triangles", &[None, Some(3)])?;
    a.outer_iter()
        .map(|r| {
            let ok = r.iter().all(|&x| x >= 0.0 && x.fract() == 0.0 && x < u32::MAX as f64);
            if ok {
                Ok([r[0] as u32, r[1] as u32, r[2] as u32])
            } else {
                Err(param_err(py, "triangles", format!("[{}, {}, {}]", r[0], r[1], r[2]), "must hold non-negative integer vertex indices"))
            }
        })
        .collect()
}

fn material_id(py: Python<'_>, id: i64, name: &str, n: usize) -> PyResult<MaterialId> {
    if id < 0 || id as usize >= n {
        return Err(param_err(py, name, id, &format!("unknown material id (have {n})")));
    }
    Ok(MaterialId(id as u32))
}

fn vec3_array<'py>(py: Python<'py>, v: impl ExactSizeIterator<Item = Vec3>) -> Bound<'py, PyAny> {
    let n = v.len();
    let mut flat = Vec::with_capacity(3 * n);
    for x in v {
        flat.extend_from_slice(x.as_slice());
    }
    Array2::from_shape_vec((n, 3), flat).expect("n×3").into_pyarray(py).into_any()
}

/// A discrete element simulation of spheres. SI units, z up.
#[pyclass(module = "demcal._core")]
pub struct Simulation {
    inner: dem_core::Simulation,
}

impl Simulation {
    /// Runs `n` steps with the GIL released, in chunks of about 0.1 s between which Ctrl-C is
    /// checked and `on_chunk(steps_done)` is called.
    fn run_steps(&mut self, py: Python<'_>, n: u64, mut on_chunk: impl FnMut(u64) -> PyResult<()>) -> PyResult<()> {
        let mut done = 0u64;
        let mut chunk = 16u64;
        while done < n {
            let k = chunk.min(n - done);
            let t0 = Instant::now();
            let inner = &mut self.inner;
            let result = py.allow_threads(|| inner.step_n(k));
            self.emit_warnings(py)?;
            result.map_err(|e| to_py_err(py, e))?;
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

    fn mesh(&mut self, py: Python<'_>, v: &[Vec3], t: &[[u32; 3]], mat: MaterialId, motion: CoreMotion, what: &str) -> PyResult<i64> {
        let (id, report) = self.inner.add_mesh(v, t, mat, motion, what).map_err(|e| to_py_err(py, e))?;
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

    /// Wraps an engine simulation, on `threads` threads (None: $DEMCAL_NUM_THREADS, else all cores).
    fn with_threads(py: Python<'_>, mut inner: dem_core::Simulation, threads: Option<i64>) -> PyResult<Self> {
        let threads = match threads {
            Some(t) if t < 1 => return Err(param_err(py, "threads", t, "must be >= 1 (or None for all cores)")),
            Some(t) => Some(t as usize),
            None => std::env::var("DEMCAL_NUM_THREADS").ok().and_then(|s| s.trim().parse::<usize>().ok()).filter(|&t| t >= 1),
        };
        inner.set_threads(threads).map_err(|e| to_py_err(py, e))?;
        Ok(Simulation { inner })
    }

    /// The engine's index of each row (row r = particle id r: ids are 0, 1, 2, ... and never
    /// removed), or None while the engine keeps them in that order.
    fn row_index(&self) -> Option<Vec<usize>> {
        let ids = &self.inner.particles().id;
        if ids.iter().enumerate().all(|(k, i)| i.0 == k as u64) {
            return None;
        }
        let mut idx = vec![0usize; ids.len()];
        for (k, i) in ids.iter().enumerate() {
            idx[i.0 as usize] = k;
        }
        Some(idx)
    }

    /// A per-particle array in row (id) order.
    fn rows<'py, T: Copy, U: numpy::Element>(&self, py: Python<'py>, v: &[T], f: impl Fn(T) -> U) -> Bound<'py, PyAny> {
        let out: Vec<U> = match self.row_index() {
            None => v.iter().map(|&x| f(x)).collect(),
            Some(idx) => idx.iter().map(|&k| f(v[k])).collect(),
        };
        Array1::from_vec(out).into_pyarray(py).into_any()
    }

    /// A per-particle (N, 3) array in row (id) order.
    fn rows3<'py>(&self, py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyAny> {
        match self.row_index() {
            None => vec3_array(py, v.iter().copied()),
            Some(idx) => vec3_array(py, idx.iter().map(|&k| v[k])),
        }
    }

    fn emit_warnings(&mut self, py: Python<'_>) -> PyResult<()> {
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
    #[pyo3(signature = (dt, gravity = None, threads = None))]
    fn new(py: Python<'_>, dt: f64, gravity: Option<&Bound<'_, PyAny>>, threads: Option<i64>) -> PyResult<Self> {
        let g = match gravity {
            Some(g) => vec3(py, g, "gravity")?,
            None => Vec3::new(0.0, 0.0, -9.81),
        };
        let inner = dem_core::Simulation::new(dt, g).map_err(|e| to_py_err(py, e))?;
        Self::with_threads(py, inner, threads)
    }

    /// Writes a checkpoint of the whole state (particles, walls and their motion, materials,
    /// interactions, contact histories, time, energy ledger) to `path`, atomically.
    fn save(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        let inner = &self.inner;
        py.allow_threads(|| inner.save(&path)).map_err(|e| to_py_err(py, e))
    }

    /// A simulation from a checkpoint written by `save`; continuing it gives the same bits as
    /// the run that wrote it. `threads` as in the constructor.
    #[staticmethod]
    #[pyo3(signature = (path, threads = None))]
    fn load(py: Python<'_>, path: std::path::PathBuf, threads: Option<i64>) -> PyResult<Self> {
        let inner = py.allow_threads(|| dem_core::Simulation::load(&path)).map_err(|e| to_py_err(py, e))?;
        Self::with_threads(py, inner, threads)
    }

    /// Adds a material; returns its id.
    #[pyo3(signature = (density, youngs_modulus, poisson_ratio))]
    fn add_material(&mut self, py: Python<'_>, density: f64, youngs_modulus: f64, poisson_ratio: f64) -> PyResult<i64> {
        let m = Material::new(density, youngs_modulus, poisson_ratio).map_err(|e| to_py_err(py, e))?;
        Ok(self.inner.add_material(m).0 as i64)
    }

    /// Sets the contact law between materials `m1` and `m2`.
    #[pyo3(signature = (m1, m2, restitution, sliding_friction, normal = "hertz", no_tension = false, rolling = None, k_n = None, characteristic_velocity = None))]
    #[allow(clippy::too_many_arguments)]
    fn set_interaction(
        &mut self,
        py: Python<'_>,
        m1: i64,
        m2: i64,
        restitution: f64,
        sliding_friction: f64,
        normal: &str,
        no_tension: bool,
        rolling: Option<&Bound<'_, PyAny>>,
        k_n: Option<f64>,
        characteristic_velocity: Option<f64>,
    ) -> PyResult<()> {
        let n = self.inner.materials().len();
        let a = material_id(py, m1, "m1", n)?;
        let b = material_id(py, m2, "m2", n)?;
        let normal = match (normal, k_n, characteristic_velocity) {
            ("hertz", None, None) => NormalModel::Hertz,
            ("hertz", _, _) => return Err(param_err(py, "k_n", "given", "k_n and characteristic_velocity apply to normal='hooke' only")),
            ("hooke", Some(k), None) => NormalModel::Hooke(HookeStiffness::Given(k)),
            ("hooke", None, Some(v)) => NormalModel::Hooke(HookeStiffness::FromImpactVelocity(v)),
            ("hooke", _, _) => return Err(param_err(py, "k_n", format!("{k_n:?}"), "normal='hooke' needs exactly one of k_n or characteristic_velocity")),
            (other, _, _) => return Err(param_err(py, "normal", other, "unknown normal model; valid: hertz, hooke")),
        };
        let rolling = match rolling {
            None => RollingSpec::None,
            Some(r) if r.is_none() => RollingSpec::None,
            Some(r) => {
                if let Ok(m) = r.downcast::<RollingModel>() {
                    m.borrow().spec
                } else if let Ok(key) = r.extract::<String>() {
                    RollingSpec::from_key(&key).map_err(|e| to_py_err(py, e))?
                } else {
                    return Err(param_err(py, "rolling", r.repr()?, "must be None, a key, or demcal.rolling.model(...)"));
                }
            }
        };
        let p = InteractionParams::new(restitution, sliding_friction, normal, no_tension, rolling).map_err(|e| to_py_err(py, e))?;
        self.inner.set_interaction(a, b, p).map_err(|e| to_py_err(py, e))
    }

    /// Adds spheres; returns their ids. Refuses (ParameterError naming the row) a sphere that
    /// overlaps a wall or another sphere by more than `max_overlap` of the smaller radius
    /// (default: the `max_insert_overlap` property, 5 %; `inf` disables the check).
    #[pyo3(signature = (positions, radii, material, velocities = None, angular_velocities = None, max_overlap = None))]
    fn add_particles<'py>(
        &mut self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        radii: &Bound<'py, PyAny>,
        material: i64,
        velocities: Option<&Bound<'py, PyAny>>,
        angular_velocities: Option<&Bound<'py, PyAny>>,
        max_overlap: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mat = material_id(py, material, "material", self.inner.materials().len())?;

        let x = float_array(py, positions, "positions", &[None, Some(3)])?;
        let n = x.shape()[0];
        let r = float_array(py, radii, "radii", &[Some(n)])?;
        let v = rows(py, velocities, "velocities", n)?;
        let w = rows(py, angular_velocities, "angular_velocities", n)?;
        let new: Vec<NewParticle> = (0..n)
            .map(|k| NewParticle { position: Vec3::new(x[[k, 0]], x[[k, 1]], x[[k, 2]]), radius: r[k], velocity: v[k], angular_velocity: w[k] })
            .collect();
        let limit = max_overlap.unwrap_or_else(|| self.inner.max_insert_overlap());
        let ids = self.inner.add_particles_with_overlap(&new, mat, limit).map_err(|e| to_py_err(py, e))?;
        Ok(Array1::from_iter(ids.iter().map(|i| i.0 as i64)).into_pyarray(py).into_any())
    }

    /// Adds an infinite plane through `point` whose `normal` points into the free side; returns
    /// the wall id.
    #[pyo3(signature = (point, normal, material))]
    fn add_plane(&mut self, py: Python<'_>, point: &Bound<'_, PyAny>, normal: &Bound<'_, PyAny>, material: i64) -> PyResult<i64> {
        let mat = material_id(py, material, "material", self.inner.materials().len())?;
        let plane = Plane::new(vec3(py, point, "point")?, vec3(py, normal, "normal")?).map_err(|e| to_py_err(py, e))?;
        Ok(self.inner.add_plane(plane, mat).map_err(|e| to_py_err(py, e))?.0 as i64)
    }

    /// Adds an axis-aligned box `lo`–`hi`; `inside=True` keeps particles in, `False` keeps them
    /// out. Returns the wall id.
    #[pyo3(signature = (lo, hi, material, inside = true, motion = None))]
    fn add_box(
        &mut self,
        py: Python<'_>,
        lo: &Bound<'_, PyAny>,
        hi: &Bound<'_, PyAny>,
        material: i64,
        inside: bool,
        motion: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<i64> {
        let mat = material_id(py, material, "material", self.inner.materials().len())?;
        let b = AabbBox::new(vec3(py, lo, "lo")?, vec3(py, hi, "hi")?, inside).map_err(|e| to_py_err(py, e))?;
        let motion = motion_of(py, motion)?;
        Ok(self.inner.add_box(b, mat, motion).map_err(|e| to_py_err(py, e))?.0 as i64)
    }

    /// Adds a triangle mesh (vertices (N, 3) in m, triangles (M, 3) of vertex indices). Coincident
    /// vertices are merged and degenerate triangles dropped, with a `GeometryWarning` saying how
    /// many. Returns the wall id.
    #[pyo3(signature = (vertices, triangles, material, motion = None))]
    fn add_mesh(
        &mut self,
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        triangles: &Bound<'_, PyAny>,
        material: i64,
        motion: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<i64> {
        let mat = material_id(py, material, "material", self.inner.materials().len())?;
        let v = vec3s_of(&float_array(py, vertices, "vertices", &[None, Some(3)])?);
        let t = triangles_of(py, triangles)?;
        let motion = motion_of(py, motion)?;
        self.mesh(py, &v, &t, mat, motion, "triangles")
    }

    /// Adds a triangle mesh read from an ASCII or binary STL file, scaled then offset.
    #[pyo3(signature = (path, material, scale = 1.0, offset = None, motion = None))]
    fn add_stl(
        &mut self,
        py: Python<'_>,
        path: std::path::PathBuf,
        material: i64,
        scale: f64,
        offset: Option<&Bound<'_, PyAny>>,
        motion: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<i64> {
        let mat = material_id(py, material, "material", self.inner.materials().len())?;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(param_err(py, "scale", scale, "must be finite and > 0"));
        }
        let off = match offset {
            Some(o) if !o.is_none() => vec3(py, o, "offset")?,
            _ => Vec3::zeros(),
        };
        let motion = motion_of(py, motion)?;
        let (v, t) = stl::read(&path).map_err(|e| to_py_err(py, e))?;
        let v: Vec<Vec3> = v.into_iter().map(|x| x * scale + off).collect();
        self.mesh(py, &v, &t, mat, motion, &path.display().to_string())
    }

    /// Replaces a wall's prescribed motion (None: the wall stops); its current pose is kept.
    #[pyo3(signature = (wall_id, motion))]
    fn set_wall_motion(&mut self, py: Python<'_>, wall_id: i64, motion: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let w = self::wall_id(py, wall_id, self.inner.walls().len())?;
        let m = motion_of(py, motion)?;
        self.inner.set_wall_motion(w, m).map_err(|e| to_py_err(py, e))
    }

    /// Force the particles exerted on a wall in the last step, N (array of 3).
    fn wall_force<'py>(&self, py: Python<'py>, wall_id: i64) -> PyResult<Bound<'py, PyAny>> {
        let w = self::wall_id(py, wall_id, self.inner.walls().len())?;
        let f = self.inner.wall_force(w).map_err(|e| to_py_err(py, e))?;
        Ok(Array1::from_vec(vec![f.x, f.y, f.z]).into_pyarray(py).into_any())
    }

    /// Torque of those forces about the point `about`, N·m (array of 3).
    #[pyo3(signature = (wall_id, about = None))]
    fn wall_torque<'py>(&self, py: Python<'py>, wall_id: i64, about: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyAny>> {
        let w = self::wall_id(py, wall_id, self.inner.walls().len())?;
        let c = match about {
            Some(a) if !a.is_none() => vec3(py, a, "about")?,
            _ => Vec3::zeros(),
        };
        let t = self.inner.wall_torque(w, c).map_err(|e| to_py_err(py, e))?;
        Ok(Array1::from_vec(vec![t.x, t.y, t.z]).into_pyarray(py).into_any())
    }

    /// Current vertex positions of a wall's surface (N, 3), m: a mesh's vertices, a box's eight
    /// corners, a plane's drawing square (side 1 m).
    fn wall_vertices<'py>(&self, py: Python<'py>, wall_id: i64) -> PyResult<Bound<'py, PyAny>> {
        let w = self::wall_id(py, wall_id, self.inner.walls().len())?;
        let (v, _) = self.inner.wall(w).map_err(|e| to_py_err(py, e))?.surface(1.0);
        Ok(vec3_array(py, v.into_iter()))
    }

    /// A wall's surface as (vertices (N, 3), triangles (M, 3)), for output; planes are drawn as
    /// a square of side `plane_size` m.
    #[pyo3(signature = (wall_id, plane_size = 1.0))]
    fn wall_surface<'py>(&self, py: Python<'py>, wall_id: i64, plane_size: f64) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let w = self::wall_id(py, wall_id, self.inner.walls().len())?;
        let (v, t) = self.inner.wall(w).map_err(|e| to_py_err(py, e))?.surface(plane_size);
        let tri = Array2::from_shape_vec((t.len(), 3), t.iter().flatten().map(|&i| i as i64).collect()).expect("m×3");
        Ok((vec3_array(py, v.into_iter()), tri.into_pyarray(py).into_any()))
    }

    /// Material id of each wall.
    #[getter]
    fn wall_materials<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        Array1::from_iter(self.inner.walls().iter().map(|w| w.material.0 as i64)).into_pyarray(py).into_any()
    }

    /// Advances `n` steps (GIL released; Ctrl-C stops between chunks).
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: i64) -> PyResult<()> {
        if n < 0 {
            return Err(param_err(py, "n", n, "must be >= 0"));
        }
        self.run_steps(py, n as u64, |_| Ok(()))
    }

    /// Runs for `duration` seconds (rounded to whole steps), optionally with a progress bar.
    #[pyo3(signature = (duration, progress = false))]
    fn run(&mut self, py: Python<'_>, duration: f64, progress: bool) -> PyResult<()> {
        let n = self.inner.steps_for(duration).map_err(|e| to_py_err(py, e))?;
        if !progress {
            return self.run_steps(py, n, |_| Ok(()));
        }
        let kwargs = PyDict::new(py);
        kwargs.set_item("total", n)?;
        kwargs.set_item("unit", "step")?;
        kwargs.set_item("desc", "demcal")?;
        let bar = py.import("tqdm")?.getattr("tqdm")?.call((), Some(&kwargs))?;
        let result = self.run_steps(py, n, |k| bar.call_method1("update", (k,)).map(|_| ()));
        bar.call_method0("close")?;
        result
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }
    /// Time step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }
    /// Steps completed.
    #[getter]
    fn steps(&self) -> u64 {
        self.inner.steps()
    }
    /// Gravity, m/s².
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let g = self.inner.gravity();
        PyTuple::new(py, [g.x, g.y, g.z])
    }
    /// Number of particles.
    #[getter]
    fn n_particles(&self) -> usize {
        self.inner.particles().len()
    }
    /// Number of threads the engine's force loops use.
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }
    /// Number of walls.
    #[getter]
    fn n_walls(&self) -> usize {
        self.inner.walls().len()
    }
    /// Active contacts (particle pairs and wall contacts) of the last force evaluation.
    #[getter]
    fn n_contacts(&self) -> usize {
        self.inner.n_contacts()
    }
    /// Times the Verlet neighbour list has been built.
    #[getter]
    fn neighbor_builds(&self) -> u64 {
        self.inner.neighbor_builds()
    }
    /// Bytes the engine holds for particles, neighbour list and contacts (wall meshes excluded);
    /// `by_part=True` gives a dict of the parts instead.
    #[pyo3(signature = (by_part = false))]
    fn memory_bytes<'py>(&self, py: Python<'py>, by_part: bool) -> PyResult<Bound<'py, PyAny>> {
        if !by_part {
            return Ok(self.inner.memory_bytes().into_pyobject(py)?.into_any());
        }
        let d = PyDict::new(py);
        for (k, v) in self.inner.memory_report() {
            d.set_item(k, v)?;
        }
        Ok(d.into_any())
    }
    /// Wall-clock seconds spent in each phase of the step so far, like LAMMPS' breakdown:
    /// {"steps", "neighbor", "pairs", "walls", "reduce", "integrate", "other", "total"}.
    /// `reset=True` restarts the clocks after reading them.
    #[pyo3(signature = (reset = false))]
    fn timings<'py>(&mut self, py: Python<'py>, reset: bool) -> PyResult<Bound<'py, PyDict>> {
        let t = self.inner.timings();
        if reset {
            self.inner.reset_timings();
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
    }
    /// Stable particle ids (copy): 0, 1, 2, ... in the order the particles were added, which is
    /// the row order of every per-particle array (the engine may keep them in another order).
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows(py, &self.inner.particles().id, |i| i.0 as i64)
    }
    /// Positions (N, 3), m (copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows3(py, &self.inner.particles().state.position)
    }
    /// Velocities (N, 3), m/s (copy).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows3(py, &self.inner.particles().state.velocity)
    }
    /// Angular velocities (N, 3), rad/s (copy).
    #[getter]
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows3(py, &self.inner.particles().state.angular_velocity)
    }
    /// Total forces (contacts + gravity) of the last evaluation (N, 3), N (copy).
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows3(py, &self.inner.particles().state.force)
    }
    /// Radii (N,), m (copy).
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows(py, &self.inner.particles().radius, |r| r)
    }
    /// Masses (N,), kg (copy).
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows(py, &self.inner.particles().mass, |m| m)
    }
    /// Material id of each particle (N,) (copy).
    #[getter]
    fn materials<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.rows(py, &self.inner.particles().material, |m| m.0 as i64)
    }

    /// Steps between spatial re-orderings of the particles in memory (0: never; default 1000;
    /// beds under 2048 particles are never re-ordered). Rows of every array stay in id order.
    #[getter]
    fn sort_every(&self) -> u64 {
        self.inner.sort_every()
    }

    #[setter]
    fn set_sort_every(&mut self, steps: u64) {
        self.inner.set_sort_every(steps);
    }

    /// The neighbour list's skin as a fraction of the smallest radius (default 0.2). Larger: fewer
    /// list rebuilds, more candidate pairs per step (beds of a wide size range may gain). The
    /// physics does not depend on it.
    #[getter]
    fn skin(&self) -> f64 {
        self.inner.skin()
    }

    #[setter]
    fn set_skin(&mut self, py: Python<'_>, fraction: f64) -> PyResult<()> {
        self.inner.set_skin(fraction).map_err(|e| to_py_err(py, e))
    }

    /// Largest overlap a new sphere may have with a wall or another sphere, as a fraction of the
    /// smaller radius (default 0.05; `inf` disables the check).
    #[getter]
    fn max_insert_overlap(&self) -> f64 {
        self.inner.max_insert_overlap()
    }

    #[setter]
    fn set_max_insert_overlap(&mut self, py: Python<'_>, fraction: f64) -> PyResult<()> {
        self.inner.set_max_insert_overlap(fraction).map_err(|e| to_py_err(py, e))
    }

    /// Whether each particle-pair contact's forces are kept for `contacts()` (default True).
    /// False skips writing them (about 70 B per contact and step): `contacts()` then gives NaN
    /// forces and torques for particle pairs (overlaps, normals and wall contacts as ever), and
    /// the run's results are the same bits. Turning it back on takes effect from the next step.
    #[getter]
    fn keep_pair_forces(&self) -> bool {
        self.inner.keeps_pair_forces()
    }

    #[setter]
    fn set_keep_pair_forces(&mut self, keep: bool) {
        self.inner.set_keep_pair_forces(keep);
    }

    /// Whether the energy ledger is kept (set True before the run: it resets the ledger).
    #[getter]
    fn track_energy(&self) -> bool {
        self.inner.energy_tracking()
    }

    #[setter]
    fn set_track_energy(&mut self, on: bool) {
        self.inner.set_energy_tracking(on);
    }

    /// Every term of the energy balance, J: kinetic (translational, rotational), gravitational
    /// potential, elastic energy in the contacts (normal, tangential, rolling), work done by
    /// moving walls, energy dissipated since tracking began (normal damping, tangential damping,
    /// sliding friction, rolling resistance), and `total` = K + V + U + D − W, constant in a
    /// closed system. Needs `track_energy = True`.
    fn energy<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.inner.energy().map_err(|e| to_py_err(py, e))?;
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
            ("dissipated", e.dissipated()),
            ("total", e.total()),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// (translational, rotational) kinetic energy, J.
    fn kinetic_energy(&self) -> (f64, f64) {
        self.inner.particles().kinetic_energy()
    }

    /// Active contacts of the last force evaluation as equal-length arrays. `j` is a particle id,
    /// or −1 − wall id for walls. Forces act on particle `i` (NaN for particle pairs while
    /// `keep_pair_forces` is False).
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.contacts();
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
    }

    /// Time-step criteria for an impact at `v_impact` m/s, and the recommended step.
    fn suggest_dt<'py>(&self, py: Python<'py>, v_impact: f64) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.suggest_dt(v_impact).map_err(|e| to_py_err(py, e))?;
        let d = PyDict::new(py);
        d.set_item("rayleigh_time", s.rayleigh_time)?;
        d.set_item("hertz_time", s.hertz_time)?;
        d.set_item("impact_velocity", s.impact_velocity)?;
        d.set_item("recommended", s.recommended)?;
        d.set_item("rolling_time", s.rolling_time)?;
        d.set_item("limited_by", s.limited_by)?;
        d.set_item("dt", self.inner.dt())?;
        d.set_item("warning", s.warning(self.inner.dt()))?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(dt={:e}, n_particles={}, n_walls={}, time={})",
            self.inner.dt(),
            self.inner.particles().len(),
            self.inner.walls().len(),
            self.inner.time()
        )
    }
}

/// Translation of a wall at `velocity` (m/s) during [start, stop) s.
#[pyclass(module = "demcal._core", frozen)]
pub struct Translate {
    inner: CoreTranslate,
}

#[pymethods]
impl Translate {
    #[new]
    #[pyo3(signature = (velocity, start = 0.0, stop = f64::INFINITY))]
    fn new(py: Python<'_>, velocity: &Bound<'_, PyAny>, start: f64, stop: f64) -> PyResult<Self> {
        Ok(Translate { inner: CoreTranslate::new(vec3(py, velocity, "velocity")?, start, stop).map_err(|e| to_py_err(py, e))? })
    }
    fn __repr__(&self) -> String {
        let v = self.inner.velocity;
        format!("Translate(velocity=({}, {}, {}), start={}, stop={})", v.x, v.y, v.z, self.inner.start, self.inner.stop)
    }
}

/// Rotation of a wall at `omega` rad/s about `axis` through `axis_point` during [start, stop) s.
#[pyclass(module = "demcal._core", frozen)]
pub struct Rotate {
    inner: CoreRotate,
}

#[pymethods]
impl Rotate {
    #[new]
    #[pyo3(signature = (axis_point, axis, omega, start = 0.0, stop = f64::INFINITY))]
    fn new(py: Python<'_>, axis_point: &Bound<'_, PyAny>, axis: &Bound<'_, PyAny>, omega: f64, start: f64, stop: f64) -> PyResult<Self> {
        let r = CoreRotate::new(vec3(py, axis_point, "axis_point")?, vec3(py, axis, "axis")?, omega, start, stop).map_err(|e| to_py_err(py, e))?;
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

/// Reads an ASCII or binary STL file: (vertices (3M, 3), triangles (M, 3)).
#[pyfunction]
fn read_stl<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (v, t) = stl::read(&path).map_err(|e| to_py_err(py, e))?;
    let tri = Array2::from_shape_vec((t.len(), 3), t.iter().flatten().map(|&i| i as i64).collect()).expect("m×3");
    Ok((vec3_array(py, v.into_iter()), tri.into_pyarray(py).into_any()))
}

/// Writes an STL file (binary by default).
#[pyfunction]
#[pyo3(signature = (path, vertices, triangles, binary = true))]
fn write_stl(py: Python<'_>, path: std::path::PathBuf, vertices: &Bound<'_, PyAny>, triangles: &Bound<'_, PyAny>, binary: bool) -> PyResult<()> {
    let v = vec3s_of(&float_array(py, vertices, "vertices", &[None, Some(3)])?);
    let t = triangles_of(py, triangles)?;
    if let Some(bad) = t.iter().find(|t| t.iter().any(|&i| i as usize >= v.len())) {
        return Err(param_err(py, "triangles", format!("{bad:?}"), &format!("vertex index beyond the {} vertices", v.len())));
    }
    stl::write(&path, &v, &t, binary).map_err(|e| to_py_err(py, e))
}

/// A rolling-resistance model with its coefficients; build it with `demcal.rolling.model`.
#[pyclass(module = "demcal._core", frozen)]
pub struct RollingModel {
    spec: RollingSpec,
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
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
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

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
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
fn rolling_model(py: Python<'_>, key: &str, params: &Bound<'_, PyDict>) -> PyResult<RollingModel> {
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
            return Err(param_err(py, &name, v.repr()?, "must be a number (or a text for stiffness and mu_r_unit)"));
        };
        given.push((name, value));
    }
    let spec = RollingSpec::build(key, &given).map_err(|e| to_py_err(py, e))?;
    Ok(RollingModel { spec })
}

/// The registry: for each model its key, group and parameters (name, unit, default, doc).
#[pyfunction]
fn rolling_registry<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    REGISTRY
        .iter()
        .map(|m| {
            let d = PyDict::new(py);
            d.set_item("key", m.key)?;
            d.set_item("group", m.group)?;
            let params: PyResult<Vec<Bound<'py, PyDict>>> = m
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

/// The compiled core of demcal.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulation>()?;
    m.add_class::<RollingModel>()?;
    m.add_class::<Translate>()?;
    m.add_class::<Rotate>()?;
    m.add_function(wrap_pyfunction!(read_stl, m)?)?;
    m.add_function(wrap_pyfunction!(write_stl, m)?)?;
    m.add_function(wrap_pyfunction!(rolling_model, m)?)?;
    m.add_function(wrap_pyfunction!(rolling_registry, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
