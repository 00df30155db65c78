//! Python values to engine values and back: arrays checked for shape, ids checked for range.

use dem_core::{MaterialId, Vec3, WallId};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;

use crate::error::{param_err, Res};
use dem_core::error::try_room;

/// `obj` as an owned float64 array, via `numpy.asarray`, with its shape checked against `shape`
/// (`None` = any length). Errors name the argument.
pub(crate) fn float_array(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str, shape: &[Option<usize>]) -> Res<numpy::ndarray::ArrayD<f64>> {
    let np = py.import("numpy")?;
    let kw = pyo3::types::PyDict::new(py);
    kw.set_item("copy", false)?;
    let arr = np.call_method1("asarray", (obj,)).and_then(|a| a.call_method("astype", ("float64",), Some(&kw)));
    let arr = match arr {
        Ok(a) => a,
        Err(_) => return Err(param_err(name, obj.repr()?, "must be convertible to a float array")),
    };
    let arr = arr.downcast_into::<PyArrayDyn<f64>>().map_err(|_| param_err(name, "?", "must be a float array"))?;
    let view = arr.readonly();
    let view = view.as_array();
    let mut flat = Vec::new();
    try_room(&mut flat, view.len(), || format!("a copy of {name} ({} numbers)", view.len()))?;
    flat.extend(view.iter().copied());
    let a = numpy::ndarray::ArrayD::from_shape_vec(view.raw_dim(), flat).expect("the view's shape");
    let ok = a.ndim() == shape.len() && a.shape().iter().zip(shape).all(|(&got, want)| want.is_none_or(|w| w == got));
    if !ok {
        let want: Vec<String> = shape.iter().map(|s| s.map_or("N".to_string(), |v| v.to_string())).collect();
        return Err(param_err(name, format!("array of shape {:?}", a.shape()), &format!("must have shape ({})", want.join(", "))));
    }
    Ok(a)
}

pub(crate) fn vec3(py: Python<'_>, obj: &Bound<'_, PyAny>, name: &str) -> Res<Vec3> {
    let a = float_array(py, obj, name, &[Some(3)])?;
    Ok(Vec3::new(a[0], a[1], a[2]))
}

/// `n` rows of 3 (zeros when `obj` is None), or a `MemoryError` if they do not fit.
pub(crate) fn rows(py: Python<'_>, obj: Option<&Bound<'_, PyAny>>, name: &str, n: usize) -> Res<Vec<Vec3>> {
    let mut out = Vec::new();
    try_room(&mut out, n, || format!("{n} {name}"))?;
    match obj {
        Some(o) if !o.is_none() => {
            let a = float_array(py, o, name, &[Some(n), Some(3)])?;
            out.extend(a.outer_iter().map(|r| Vec3::new(r[0], r[1], r[2])));
        }
        _ => out.resize(n, Vec3::zeros()),
    }
    Ok(out)
}

pub(crate) fn wall_id(id: i64, n: usize) -> Res<WallId> {
    if id < 0 || id as usize >= n {
        return Err(param_err("wall_id", id, &format!("unknown wall (have {n})")));
    }
    Ok(WallId(id as u32))
}

pub(crate) fn vec3s_of(a: &numpy::ndarray::ArrayD<f64>) -> Vec<Vec3> {
    a.outer_iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect()
}

pub(crate) fn triangles_of(py: Python<'_>, obj: &Bound<'_, PyAny>) -> Res<Vec<[u32; 3]>> {
    let a = float_array(py, obj, "triangles", &[None, Some(3)])?;
    a.outer_iter()
        .map(|r| {
            let ok = r.iter().all(|&x| x >= 0.0 && x.fract() == 0.0 && x < u32::MAX as f64);
            if ok {
                Ok([r[0] as u32, r[1] as u32, r[2] as u32])
            } else {
                Err(param_err("triangles", format!("[{}, {}, {}]", r[0], r[1], r[2]), "must hold non-negative integer vertex indices"))
            }
        })
        .collect()
}

pub(crate) fn material_id(id: i64, name: &str, n: usize) -> Res<MaterialId> {
    if id < 0 || id as usize >= n {
        return Err(param_err(name, id, &format!("unknown material id (have {n})")));
    }
    Ok(MaterialId(id as u32))
}

pub(crate) fn vec3_array<'py>(py: Python<'py>, v: impl ExactSizeIterator<Item = Vec3>) -> Bound<'py, PyAny> {
    let n = v.len();
    let mut flat = Vec::with_capacity(3 * n);
    for x in v {
        flat.extend_from_slice(x.as_slice());
    }
    Array2::from_shape_vec((n, 3), flat).expect("n×3").into_pyarray(py).into_any()
}

/// `a` with numpy's `writeable` flag cleared: the engine's state is changed through its
/// methods, and a write into a copy raises instead of doing nothing.
pub(crate) fn read_only(a: Bound<'_, PyAny>) -> Res<Bound<'_, PyAny>> {
    a.getattr("flags")?.setattr("writeable", false)?;
    Ok(a)
}
