//! Vector type used throughout the engine (nalgebra's, so walls can hand it to parry unchanged).

/// A 3-vector of `f64` in SI units; z is up by convention.
pub type Vec3 = nalgebra::Vector3<f64>;

/// `v` with its component along the unit vector `n` removed.
#[inline(always)]
pub fn tangential_part(v: &Vec3, n: &Vec3) -> Vec3 {
    v - n * v.dot(n)
}

/// Rotates a history vector into the tangent plane of `n`, keeping its length.
///
/// Contact histories (tangential and rolling springs) live in the tangent plane of the contact.
/// When the contact normal turns, the stored vector is projected onto the new plane and
/// rescaled to its old length, as LIGGGHTS and LAMMPS do.
///
/// The rescaling factor is 1/√(1 − q), q = (h·n)²/|h|² the squared sine of the tilt. From one
/// step to the next the normal turns little (q ~ 1e-8), and there the factor is its series
/// 1 + q/2 + 3q²/8 + 5q³/16, whose error 35q⁴/128 is below 3e-17 for q < 1e-4: the length is
/// kept to rounding without a square root, the slowest step of a contact. Larger tilts take the
/// root.
#[inline(always)]
pub fn rotate_into_plane(h: &Vec3, n: &Vec3) -> Vec3 {
    let len2 = h.norm_squared();
    if len2 == 0.0 {
        return *h;
    }
    let hn = h.dot(n);
    let p = h - n * hn;
    let q = hn * hn / len2;
    if q < 1e-4 {
        return p * (1.0 + q * (0.5 + q * (0.375 + q * 0.3125)));
    }
    let plen2 = p.norm_squared();
    if plen2 > 0.0 {
        p * (len2 / plen2).sqrt()
    } else {
        Vec3::zeros()
    }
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
