//! Infinite plane wall.
//!
//! The plane through `point` with unit `normal` bounds the half-space the normal points into;
//! the other side is solid. A sphere with centre distance h = (x − p)·n̂ touches it when
//! δ = R − h > 0; the contact normal is n̂. A sphere whose centre has crossed the plane is
//! pushed back (δ > R), never released.

use crate::error::{DemError, Result};
use crate::math::Vec3;
use crate::walls::WallContact;

/// A plane through a point with a unit normal.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Plane {
    /// A point on the plane, m.
    pub point: Vec3,
    /// Unit normal, pointing into the free half-space.
    pub normal: Vec3,
}

impl Plane {
    /// Builds a plane; the normal is normalised and must be finite and non-zero.
    pub fn new(point: Vec3, normal: Vec3) -> Result<Self> {
        if !point.iter().all(|c| c.is_finite()) {
            return Err(DemError::param("point", format!("{:?}", point.as_slice()), "must be finite"));
        }
        let len = normal.norm();
        if !(len.is_finite() && len > 0.0) {
            return Err(DemError::param("normal", format!("{:?}", normal.as_slice()), "must be finite and non-zero"));
        }
        Ok(Plane { point, normal: normal / len })
    }

    /// Contact with a sphere, if any.
    #[inline]
    pub fn contact(&self, x: &Vec3, r: f64) -> Option<WallContact> {
        let h = (x - self.point).dot(&self.normal);
        let overlap = r - h;
        (overlap > 0.0).then_some(WallContact { normal: self.normal, overlap })
    }
}
