//! Walls: rigid, infinitely massive boundaries with a material.
//!
//! Today: infinite planes ([`plane`]). Boxes, triangle meshes (through parry) and prescribed
//! motion are added by the walls work behind [`WallShape`].

pub mod plane;

use crate::material::MaterialId;
use crate::math::Vec3;
pub use plane::Plane;

/// Stable id of a wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct WallId(pub u32);

/// The geometry of a wall.
#[derive(Debug, Clone, PartialEq)]
pub enum WallShape {
    /// An infinite plane (half-space).
    Plane(Plane),
}

/// A contact between a sphere and a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact {
    /// Unit normal from the wall into the particle.
    pub normal: Vec3,
    /// Overlap δ > 0, m.
    pub overlap: f64,
}

/// A wall with its material and the load it carried in the last force evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// Geometry.
    pub shape: WallShape,
    /// Material.
    pub material: MaterialId,
    /// Sum of contact forces the particles exert on this wall, N.
    pub force: Vec3,
    /// Sum of the torques of those forces about the origin, N·m.
    pub torque: Vec3,
}

impl Wall {
    /// Contact of a sphere (centre `x`, radius `r`) with this wall, if they overlap.
    #[inline]
    pub fn contact(&self, x: &Vec3, r: f64) -> Option<WallContact> {
        match &self.shape {
            WallShape::Plane(p) => p.contact(x, r),
        }
    }

    /// Angular velocity of the wall, rad/s (walls are static for now).
    #[inline]
    pub fn angular_velocity(&self) -> Vec3 {
        Vec3::zeros()
    }

    /// Velocity of the wall's material point at `x`, m/s (walls are static for now).
    #[inline]
    pub fn velocity_at(&self, _x: &Vec3) -> Vec3 {
        Vec3::zeros()
    }
}
