//! Geometric packings (no dynamics): sequential deposition.

use pyo3::prelude::*;

use crate::convert::{float_array, vec3, vec3_array};
use crate::error::{param_err, Error, Res};

/// Sequential deposition with rolling (`dem_core::packing::deposit`): each sphere of `radii` in
/// turn dropped at each of its candidate positions `candidates` (shape (N, K, 2)) into the box
/// whose floor is z = `lo[2]` and whose walls are x = `lo[0]`, `hi[0]`, y = `lo[1]`, `hi[1]`,
/// rolled into a pocket and placed where it rests lowest, over the spheres `resting` (centres
/// (M, 3)) of `resting_radii` (M) if given. Returns the centres (N, 3).
#[pyfunction]
#[pyo3(signature = (radii, candidates, lo, hi, resting = None, resting_radii = None))]
pub(crate) fn deposit<'py>(
    py: Python<'py>,
    radii: &Bound<'_, PyAny>,
    candidates: &Bound<'_, PyAny>,
    lo: &Bound<'_, PyAny>,
    hi: &Bound<'_, PyAny>,
    resting: Option<&Bound<'_, PyAny>>,
    resting_radii: Option<&Bound<'_, PyAny>>,
) -> Res<Bound<'py, PyAny>> {
    let lo = vec3(py, lo, "lo")?;
    let hi = float_array(py, hi, "hi", &[Some(2)])?;
    let r = float_array(py, radii, "radii", &[None])?;
    let c = float_array(py, candidates, "candidates", &[None, None, Some(2)])?;
    if c.shape()[0] != r.len() {
        return Err(param_err("candidates", format!("array of shape {:?}", c.shape()), &format!("must have one row per radius ({})", r.len())));
    }
    let k = c.shape()[1];
    let cand: Vec<[f64; 2]> = c.as_slice().expect("owned, standard layout").chunks_exact(2).map(|p| [p[0], p[1]]).collect();
    let radii: Vec<f64> = r.iter().copied().collect();
    let rest: Vec<([f64; 3], f64)> = match (resting, resting_radii) {
        (None, None) => Vec::new(),
        (Some(x), Some(rr)) => {
            let x = float_array(py, x, "resting", &[None, Some(3)])?;
            let rr = float_array(py, rr, "resting_radii", &[Some(x.shape()[0])])?;
            x.as_slice().expect("owned, standard layout").chunks_exact(3).zip(rr.iter()).map(|(p, &r)| ([p[0], p[1], p[2]], r)).collect()
        }
        _ => return Err(param_err("resting", "one of resting, resting_radii", "give both or neither")),
    };
    let placed = py.allow_threads(|| dem_core::packing::deposit_onto(&radii, &cand, k, [lo.x, lo.y, lo.z], [hi[0], hi[1]], &rest)).map_err(Error::from)?;
    Ok(vec3_array(py, placed.into_iter().map(dem_core::Vec3::from)))
}
