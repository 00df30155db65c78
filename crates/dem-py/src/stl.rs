//! STL files in and out.

use dem_core::walls::stl;
use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;

use crate::convert::{float_array, triangles_of, vec3_array, vec3s_of};
use crate::error::{param_err, Error, Res};

/// Reads an ASCII or binary STL file: (vertices (3M, 3), triangles (M, 3)).
#[pyfunction]
pub(crate) fn read_stl<'py>(py: Python<'py>, path: std::path::PathBuf) -> Res<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (v, t) = stl::read(&path)?;
    let tri = Array2::from_shape_vec((t.len(), 3), t.iter().flatten().map(|&i| i as i64).collect()).expect("m×3");
    Ok((vec3_array(py, v.into_iter()), tri.into_pyarray(py).into_any()))
}

/// Writes an STL file (binary by default).
#[pyfunction]
#[pyo3(signature = (path, vertices, triangles, binary = true))]
pub(crate) fn write_stl(py: Python<'_>, path: std::path::PathBuf, vertices: &Bound<'_, PyAny>, triangles: &Bound<'_, PyAny>, binary: bool) -> Res<()> {
    let v = vec3s_of(&float_array(py, vertices, "vertices", &[None, Some(3)])?);
    let t = triangles_of(py, triangles)?;
    if let Some(bad) = t.iter().find(|t| t.iter().any(|&i| i as usize >= v.len())) {
        return Err(param_err("triangles", format!("{bad:?}"), &format!("vertex index beyond the {} vertices", v.len())));
    }
    stl::write(&path, &v, &t, binary).map_err(Error::from)
}
