//! Vector type used throughout the engine (nalgebra's, so walls can hand it to parry unchanged).

/// A 3-vector of `f64` in SI units; z is up by convention.
pub type Vec3 = nalgebra::Vector3<f64>;

/// `v` with its component along the unit vector `n` removed ([`crate::real::tangential_part`]).
#[inline(always)]
pub fn tangential_part(v: &Vec3, n: &Vec3) -> Vec3 {
    crate::real::tangential_part::<f64>(v, n)
}

/// A history vector rotated into the tangent plane of `n`, its length kept
/// ([`crate::real::rotate_into_plane`], where the method is described).
#[inline(always)]
pub fn rotate_into_plane(h: &Vec3, n: &Vec3) -> Vec3 {
    crate::real::rotate_into_plane::<f64>(h, n)
}

/// Whether every component of `v` is finite.
#[inline]
pub fn finite(v: &Vec3) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// Whether a pose is finite with a unit rotation (to rounding).
pub fn finite_pose(p: &nalgebra::Isometry3<f64>) -> bool {
    finite(&p.translation.vector) && p.rotation.coords.iter().all(|c| c.is_finite()) && (p.rotation.coords.norm() - 1.0).abs() < 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The series branch keeps the length to rounding, on both sides of its threshold.
    #[test]
    fn rotation_keeps_the_length_for_small_and_large_tilts() {
        let n = Vec3::new(0.3, -0.4, 1.0).normalize();
        let t = n.cross(&Vec3::x()).normalize();
        for tilt in [0.0f64, 1e-9, 1e-6, 1e-3, 9.9e-3, 1.01e-2, 0.1, 1.0, 1.5] {
            let h = (t * tilt.cos() + n * tilt.sin()) * 2.5e-4;
            let r = rotate_into_plane(&h, &n);
            assert!(r.dot(&n).abs() < 1e-18, "tilt {tilt}: normal part {}", r.dot(&n));
            assert!((r.norm() / h.norm() - 1.0).abs() < 4e-16, "tilt {tilt}: length ratio {}", r.norm() / h.norm());
        }
    }
}
