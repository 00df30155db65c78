//! The boundaries of a simulation from Python: walls (planes, boxes, meshes, STL files) and
//! their motion and loads, and periodic axes.

use super::Simulation;
use crate::convert::*;
use crate::error::{param_err, Error, Res};
use crate::motion::motion_of;
use dem_core::walls::stl;
use dem_core::walls::Motion as CoreMotion;
use dem_core::{AabbBox, Plane, Vec3, WallShape};
use numpy::ndarray::{Array1, Array2};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pymethods]
impl Simulation {
    /// Adds an infinite plane through `point` whose `normal` points into the free side; returns
    /// the wall id. Every wall method refuses (ParameterError naming the particle) a wall that
    /// overlaps an existing sphere by more than `max_overlap` of its radius (default: the
    /// `max_insert_overlap` property; `inf` disables the check).
    #[pyo3(signature = (point, normal, material, max_overlap = None))]
    fn add_plane(&self, py: Python<'_>, point: &Bound<'_, PyAny>, normal: &Bound<'_, PyAny>, material: i64, max_overlap: Option<f64>) -> Res<i64> {
        self.write(|this| {
            let mat = material_id(material, "material", this.inner.materials().len())?;
            let plane = Plane::new(vec3(py, point, "point")?, vec3(py, normal, "normal")?)?;
            let limit = max_overlap.unwrap_or_else(|| this.inner.max_insert_overlap());
            Ok(this.inner.add_wall_with_overlap(WallShape::Plane(plane), mat, CoreMotion::default(), limit)?.0 as i64)
        })
    }

    /// Adds an axis-aligned box `lo`–`hi`; `inside=True` keeps particles in, `False` keeps them
    /// out. Returns the wall id.
    #[pyo3(signature = (lo, hi, material, inside = true, motion = None, max_overlap = None))]
    fn add_box(
        &self,
        py: Python<'_>,
        lo: &Bound<'_, PyAny>,
        hi: &Bound<'_, PyAny>,
        material: i64,
        inside: bool,
        motion: Option<&Bound<'_, PyAny>>,
        max_overlap: Option<f64>,
    ) -> Res<i64> {
        self.write(|this| {
            let mat = material_id(material, "material", this.inner.materials().len())?;
            let b = AabbBox::new(vec3(py, lo, "lo")?, vec3(py, hi, "hi")?, inside)?;
            let motion = motion_of(motion)?;
            let limit = max_overlap.unwrap_or_else(|| this.inner.max_insert_overlap());
            Ok(this.inner.add_wall_with_overlap(WallShape::Box(b), mat, motion, limit)?.0 as i64)
        })
    }

    /// Adds a triangle mesh (vertices (N, 3) in m, triangles (M, 3) of vertex indices). Coincident
    /// vertices are merged and degenerate triangles dropped, with a `GeometryWarning` saying how
    /// many. Returns the wall id.
    #[pyo3(signature = (vertices, triangles, material, motion = None, max_overlap = None))]
    fn add_mesh(
        &self,
        py: Python<'_>,
        vertices: &Bound<'_, PyAny>,
        triangles: &Bound<'_, PyAny>,
        material: i64,
        motion: Option<&Bound<'_, PyAny>>,
        max_overlap: Option<f64>,
    ) -> Res<i64> {
        self.write(|this| {
            let mat = material_id(material, "material", this.inner.materials().len())?;
            let v = vec3s_of(&float_array(py, vertices, "vertices", &[None, Some(3)])?);
            let t = triangles_of(py, triangles)?;
            let motion = motion_of(motion)?;
            this.mesh(py, &v, &t, mat, motion, "triangles", max_overlap)
        })
    }

    /// Adds a triangle mesh read from an ASCII or binary STL file, scaled then offset.
    #[pyo3(signature = (path, material, scale = 1.0, offset = None, motion = None, max_overlap = None))]
    fn add_stl(
        &self,
        py: Python<'_>,
        path: std::path::PathBuf,
        material: i64,
        scale: f64,
        offset: Option<&Bound<'_, PyAny>>,
        motion: Option<&Bound<'_, PyAny>>,
        max_overlap: Option<f64>,
    ) -> Res<i64> {
        self.write(|this| {
            let mat = material_id(material, "material", this.inner.materials().len())?;
            if !(scale.is_finite() && scale > 0.0) {
                return Err(param_err("scale", scale, "must be finite and > 0"));
            }
            let off = match offset {
                Some(o) if !o.is_none() => vec3(py, o, "offset")?,
                _ => Vec3::zeros(),
            };
            let motion = motion_of(motion)?;
            let (v, t) = stl::read(&path)?;
            let v: Vec<Vec3> = v.into_iter().map(|x| x * scale + off).collect();
            this.mesh(py, &v, &t, mat, motion, &path.display().to_string(), max_overlap)
        })
    }

    /// Replaces a wall's prescribed motion (None: the wall stops); its current pose is kept.
    #[pyo3(signature = (wall_id, motion))]
    fn set_wall_motion(&self, wall_id: i64, motion: Option<&Bound<'_, PyAny>>) -> Res<()> {
        self.write(|this| {
            let w = self::wall_id(wall_id, this.inner.walls().len())?;
            let m = motion_of(motion)?;
            this.inner.set_wall_motion(w, m).map_err(Error::from)
        })
    }

    /// Force the particles exerted on a wall in the last step, N (array of 3).
    fn wall_force<'py>(&self, py: Python<'py>, wall_id: i64) -> Res<Bound<'py, PyAny>> {
        self.read(|this| {
            let w = self::wall_id(wall_id, this.inner.walls().len())?;
            let f = this.inner.wall_force(w)?;
            Ok(Array1::from_vec(vec![f.x, f.y, f.z]).into_pyarray(py).into_any())
        })
    }

    /// Torque of those forces about the point `about`, N·m (array of 3).
    #[pyo3(signature = (wall_id, about = None))]
    fn wall_torque<'py>(&self, py: Python<'py>, wall_id: i64, about: Option<&Bound<'py, PyAny>>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| {
            let w = self::wall_id(wall_id, this.inner.walls().len())?;
            let c = match about {
                Some(a) if !a.is_none() => vec3(py, a, "about")?,
                _ => Vec3::zeros(),
            };
            let t = this.inner.wall_torque(w, c)?;
            Ok(Array1::from_vec(vec![t.x, t.y, t.z]).into_pyarray(py).into_any())
        })
    }

    /// Current vertex positions of a wall's surface (N, 3), m: a mesh's vertices, a box's eight
    /// corners, a plane's drawing square (side 1 m).
    fn wall_vertices<'py>(&self, py: Python<'py>, wall_id: i64) -> Res<Bound<'py, PyAny>> {
        self.read(|this| {
            let w = self::wall_id(wall_id, this.inner.walls().len())?;
            let (v, _) = this.inner.wall(w)?.surface(1.0);
            Ok(vec3_array(py, v.into_iter()))
        })
    }

    /// A wall's surface as (vertices (N, 3), triangles (M, 3)), for output; planes are drawn as
    /// a square of side `plane_size` m.
    #[pyo3(signature = (wall_id, plane_size = 1.0))]
    fn wall_surface<'py>(&self, py: Python<'py>, wall_id: i64, plane_size: f64) -> Res<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        self.read(|this| {
            let w = self::wall_id(wall_id, this.inner.walls().len())?;
            let (v, t) = this.inner.wall(w)?.surface(plane_size);
            let tri = Array2::from_shape_vec((t.len(), 3), t.iter().flatten().map(|&i| i as i64).collect()).expect("m×3");
            Ok((vec3_array(py, v.into_iter()), tri.into_pyarray(py).into_any()))
        })
    }

    /// The kind of each wall: ``plane``, ``box`` (particles inside), ``box-outside`` (an
    /// obstacle) or ``mesh``. A box's surface (`wall_surface`) is 12 triangles, two per face, in
    /// the order −z, +z, −y, +y, −x, +x.
    #[getter]
    fn wall_kinds(&self) -> Res<Vec<&'static str>> {
        self.read(|this| {
            Ok(this
                .inner
                .walls()
                .iter()
                .map(|w| match &w.shape {
                    WallShape::Plane(_) => "plane",
                    WallShape::Box(b) if b.inside => "box",
                    WallShape::Box(_) => "box-outside",
                    WallShape::Mesh(_) => "mesh",
                })
                .collect())
        })
    }

    /// Material id of each wall.
    #[getter]
    fn wall_materials<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| Ok(Array1::from_iter(this.inner.walls().iter().map(|w| w.material.0 as i64)).into_pyarray(py).into_any()))
    }

    /// Makes `axis` ("x", "y", "z" or 0, 1, 2) periodic over [lo, hi), m; with lo and hi both
    /// None, no longer periodic. A particle that leaves through one side enters at the other
    /// (contacts across the boundary keep their histories); `images` counts the crossings.
    /// Refused if a particle lies outside the span or two would overlap through it; at the
    /// first step, if the period is no more than twice the neighbour reach (two radii of the
    /// largest particle plus the skin). Walls must be uniform along a periodic axis (a plane
    /// parallel to it, a box or mesh reaching a diameter past both ends).
    #[pyo3(signature = (axis, lo = None, hi = None))]
    fn set_periodic(&self, axis: &Bound<'_, PyAny>, lo: Option<f64>, hi: Option<f64>) -> Res<()> {
        let k = axis_of(axis)?;
        let span = match (lo, hi) {
            (Some(lo), Some(hi)) => Some((lo, hi)),
            (None, None) => None,
            _ => {
                let show = |v: Option<f64>| v.map_or("None".to_string(), |v| v.to_string());
                return Err(param_err(
                    "periodic",
                    format!("lo = {}, hi = {}", show(lo), show(hi)),
                    "give both lo and hi (or neither, to make the axis not periodic)",
                ));
            }
        };
        self.write(|this| Ok(this.inner.set_periodic(k, span)?))
    }

    /// The periodic axes: {"y": (lo, hi), ...} (empty when none is).
    #[getter]
    fn periodic<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyDict>> {
        self.read(|this| {
            let d = PyDict::new(py);
            for (k, name) in dem_core::periodic::AXES.iter().enumerate() {
                if let Some(span) = this.inner.periodic().span(k) {
                    d.set_item(name, span)?;
                }
            }
            Ok(d)
        })
    }

    /// How many periods each particle has crossed along x, y, z (N, 3) integers (LAMMPS' image
    /// flags; zeros when no axis is periodic), a read-only copy.
    #[getter]
    fn images<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| {
            let p = this.inner.particles();
            let rows: Vec<[i32; 3]> = match &p.image {
                Some(img) => match this.row_index() {
                    None => img.clone(),
                    Some(idx) => idx.iter().map(|&k| img[k]).collect(),
                },
                None => vec![[0; 3]; p.len()],
            };
            let a = Array2::from_shape_fn((rows.len(), 3), |(r, c)| rows[r][c] as i64);
            read_only(a.into_pyarray(py).into_any())
        })
    }

    /// Positions unwrapped across the periodic boundaries, `positions + images · L` (N, 3), m: where
    /// each particle would be without the boundaries (for displacements and diffusion), a
    /// read-only copy.
    #[getter]
    fn unwrapped_positions<'py>(&self, py: Python<'py>) -> Res<Bound<'py, PyAny>> {
        self.read(|this| this.rows3(py, &this.inner.unwrapped_positions()))
    }
}

/// An axis given as "x", "y", "z" or 0, 1, 2.
pub(super) fn axis_of(axis: &Bound<'_, PyAny>) -> Res<usize> {
    let bad = || param_err("axis", axis.repr().map(|r| r.to_string()).unwrap_or_default(), "must be \"x\", \"y\", \"z\" or 0, 1, 2");
    if let Ok(name) = axis.extract::<String>() {
        return dem_core::periodic::AXES.iter().position(|a| *a == name).ok_or_else(bad);
    }
    match axis.extract::<i64>() {
        Ok(k @ 0..=2) => Ok(k as usize),
        _ => Err(bad()),
    }
}
