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
#[inline(always)]
pub fn rotate_into_plane(h: &Vec3, n: &Vec3) -> Vec3 {
    let len2 = h.norm_squared();
    if len2 == 0.0 {
        return *h;
    }
    let p = tangential_part(h, n);
    let plen2 = p.norm_squared();
    if plen2 > 0.0 {
        p * (len2 / plen2).sqrt()
    } else {
        Vec3::zeros()
    }
}
