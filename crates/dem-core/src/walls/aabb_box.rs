//! Axis-aligned box walls (in the wall's own frame; a moving box turns with its pose).
//!
//! `inside`: particles live in the box; each of the six faces is a plane contact (up to three
//! at a corner), identified by the face index so its history is stable. `outside`: the box is a
//! solid obstacle; the contact is with the closest point of its surface (face, edge or corner),
//! one contact.

use crate::error::{DemError, Result};
use crate::math::Vec3;
use crate::walls::WallContact;

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AabbBox {
    /// Lower corner, m.
    pub lo: Vec3,
    /// Upper corner, m.
    pub hi: Vec3,
    /// Whether particles are inside (a container) or outside (an obstacle).
    pub inside: bool,
}

impl AabbBox {
    /// A checked box: lo < hi in every component, all finite.
    pub fn new(lo: Vec3, hi: Vec3, inside: bool) -> Result<Self> {
        for k in 0..3 {
            if !(lo[k].is_finite() && hi[k].is_finite()) || lo[k] >= hi[k] {
                return Err(DemError::param(
                    "lo",
                    format!("[{}, {}, {}] with hi = [{}, {}, {}]", lo.x, lo.y, lo.z, hi.x, hi.y, hi.z),
                    "lo must be < hi in every component, all finite",
                ));
            }
        }
        Ok(AabbBox { lo, hi, inside })
    }

    /// Contacts of a sphere, in the box frame, appended to `out` as (sub id, contact).
    pub fn contacts(&self, x: &Vec3, r: f64, out: &mut Vec<(u8, WallContact)>) {
        if self.inside {
            for k in 0..3 {
                let below = r - (x[k] - self.lo[k]);
                if below > 0.0 {
                    let mut n = Vec3::zeros();
                    n[k] = 1.0;
                    out.push((2 * k as u8, WallContact { normal: n, overlap: below }));
                }
                let above = r - (self.hi[k] - x[k]);
                if above > 0.0 {
                    let mut n = Vec3::zeros();
                    n[k] = -1.0;
                    out.push((2 * k as u8 + 1, WallContact { normal: n, overlap: above }));
                }
            }
        } else {
            let c = x.sup(&self.lo).inf(&self.hi);
            let d = x - c;
            let dist = d.norm();
            if dist > 0.0 {
                if dist < r {
                    out.push((0, WallContact { normal: d / dist, overlap: r - dist }));
                }
            } else {
                // Centre inside the box: push out through the nearest face.
                let mut best = (f64::INFINITY, 0usize, 1.0);
                for k in 0..3 {
                    for (gap, s) in [(x[k] - self.lo[k], -1.0), (self.hi[k] - x[k], 1.0)] {
                        if gap < best.0 {
                            best = (gap, k, s);
                        }
                    }
                }
                let mut n = Vec3::zeros();
                n[best.1] = best.2;
                out.push((0, WallContact { normal: n, overlap: r + best.0 }));
            }
        }
    }
}
