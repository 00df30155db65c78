//! Walls: rigid, infinitely massive boundaries with a material and prescribed motion.
//!
//! Shapes: infinite planes ([`plane`]), axis-aligned boxes with particles inside or outside
//! ([`aabb_box`]) and triangle meshes through parry ([`parry_glue`]). Each shape lives in the
//! wall's own frame; the wall's pose (a rigid transform, identity at creation) is advanced by its
//! [`motion::Motion`] every step. Contact normals point from the wall into the particle.

pub mod aabb_box;
pub mod motion;
pub mod parry_glue;
pub mod plane;
pub mod stl;

use crate::material::MaterialId;
use crate::math::Vec3;
pub use aabb_box::AabbBox;
pub use motion::{Motion, Rotate, Translate};
use nalgebra::{Isometry3, Point3};
pub use parry_glue::{MeshReport, MeshShape};
pub use plane::Plane;

/// Stable id of a wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct WallId(pub u32);

/// The geometry of a wall, in its own frame.
// A scene holds a handful of walls, read in place every step: boxing the mesh variant would add
// an indirection to each wall contact to save a few hundred bytes per wall.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum WallShape {
    /// An infinite plane (half-space).
    Plane(Plane),
    /// An axis-aligned box.
    Box(AabbBox),
    /// A triangle mesh.
    Mesh(MeshShape),
}

/// A contact between a sphere and a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact {
    /// Unit normal from the wall into the particle.
    pub normal: Vec3,
    /// Overlap δ > 0, m.
    pub overlap: f64,
}

/// A wall with its material, motion, pose and the load it carried in the last force evaluation.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    /// Geometry (wall frame).
    pub shape: WallShape,
    /// Material.
    pub material: MaterialId,
    /// Prescribed motion.
    pub motion: Motion,
    /// Current pose: wall frame → lab frame.
    pub pose: Isometry3<f64>,
    /// Sum of contact forces the particles exert on this wall, N.
    pub force: Vec3,
    /// Sum of the torques of those forces about the origin, N·m.
    pub torque: Vec3,
}

/// Largest number of simultaneous contacts one particle keeps with one mesh wall.
pub const MAX_MESH_CONTACTS: usize = 8;

impl Wall {
    /// A static wall at identity pose.
    pub fn new(shape: WallShape, material: MaterialId, motion: Motion) -> Self {
        Wall { shape, material, motion, pose: Isometry3::identity(), force: Vec3::zeros(), torque: Vec3::zeros() }
    }

    /// Contacts of a sphere (lab frame), appended to `out` as (sub-contact id, contact). Planes
    /// give one contact (id 0); inside boxes one per touched face (id = face); meshes one per
    /// touched feature (ids assigned by the caller; here 0, 1, …).
    #[inline]
    pub fn contacts(&self, x: &Vec3, r: f64, out: &mut Vec<(u8, WallContact)>) {
        let start = out.len();
        let local = if self.motion.is_static() { *x } else { self.pose.inverse_transform_point(&Point3::from(*x)).coords };
        match &self.shape {
            WallShape::Plane(p) => out.extend(p.contact(&local, r).map(|c| (0, c))),
            WallShape::Box(b) => b.contacts(&local, r, out),
            WallShape::Mesh(m) => {
                thread_local! {
                    static FOUND: std::cell::RefCell<Vec<WallContact>> = const { std::cell::RefCell::new(Vec::new()) };
                }
                FOUND.with(|f| {
                    let mut f = f.borrow_mut();
                    f.clear();
                    m.contacts(&local, r, &mut f);
                    out.extend(f.iter().take(MAX_MESH_CONTACTS).enumerate().map(|(k, c)| (k as u8, *c)));
                });
            }
        }
        if !self.motion.is_static() {
            for (_, c) in &mut out[start..] {
                c.normal = self.pose.rotation * c.normal;
            }
        }
    }

    /// Angular velocity of the wall at time `t`, rad/s.
    #[inline]
    pub fn angular_velocity(&self, t: f64) -> Vec3 {
        self.motion.angular_velocity(t)
    }

    /// Velocity of the wall's material point at `x` at time `t`, m/s.
    #[inline]
    pub fn velocity_at(&self, x: &Vec3, t: f64) -> Vec3 {
        self.motion.velocity_at(x, t)
    }

    /// Whether the wall is a mesh (its contacts need matching to keep their histories).
    pub fn is_mesh(&self) -> bool {
        matches!(self.shape, WallShape::Mesh(_))
    }

    /// Current vertices (lab frame) and triangles of the wall's surface, for output. Planes are
    /// drawn as a square of side `plane_size` centred on their point.
    /// (A box's is its 8 corners and 12 triangles, two per face, in the order −z, +z, −y, +y,
    /// −x, +x: the output code relies on it.)
    pub fn surface(&self, plane_size: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let (v, t): (Vec<Vec3>, Vec<[u32; 3]>) = match &self.shape {
            WallShape::Mesh(m) => (m.vertices(), m.triangles().to_vec()),
            WallShape::Plane(p) => {
                let a = if p.normal.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
                let u = p.normal.cross(&a).normalize() * (0.5 * plane_size);
                let w = p.normal.cross(&u);
                (vec![p.point - u - w, p.point + u - w, p.point + u + w, p.point - u + w], vec![[0, 1, 2], [0, 2, 3]])
            }
            WallShape::Box(b) => {
                let c = |i: usize| {
                    Vec3::new(if i & 1 == 0 { b.lo.x } else { b.hi.x }, if i & 2 == 0 { b.lo.y } else { b.hi.y }, if i & 4 == 0 { b.lo.z } else { b.hi.z })
                };
                let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
                let tris = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
                ((0..8).map(c).collect(), tris)
            }
        };
        (v.into_iter().map(|x| (self.pose * Point3::from(x)).coords).collect(), t)
    }
}
