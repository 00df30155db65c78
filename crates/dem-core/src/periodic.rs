//! Periodic boundaries: along each of x, y, z the domain may repeat with period L = hi − lo.
//!
//! A particle that leaves [lo, hi) on a periodic axis re-enters at the other side: its position
//! is wrapped back at the end of each step, and its image count along the axis (LAMMPS' image
//! flags) goes up or down by one, so `x + image · L` is its unwrapped position (the energy
//! ledger's potential and a user's mean squared displacement read that).
//!
//! Two particles interact through the nearest of their images (the minimum-image convention):
//! the pair's branch vector is taken across the boundary when that is shorter, so contacts
//! across it keep their tangential and rolling histories as any other. The neighbour search
//! finds such pairs by adding, for the search alone, shifted copies of the particles within
//! reach of a boundary (see [`crate::broad_phase::CellList`]); the list itself holds the
//! particles' own indices, and the force loop takes the minimum image of each listed pair.
//! With no periodic axis none of this runs: [`Periodic::active`] is false and the force loop
//! reads positions as before.
//!
//! The minimum image is unique when every listed pair is closer than L/2: each period must be
//! more than twice the longest pair reach (2 R_max + skin, or each particle's radius plus its
//! share of the skin), checked at each build of the neighbour list. Walls must be uniform along
//! a periodic axis (a plane parallel to it; a mesh or box that extends past both ends by a
//! particle diameter), since a particle is tested against the walls where it is, not at its images.

use crate::error::{DemError, Result};
use crate::math::Vec3;

/// The periodic axes of a simulation and their spans. The default has none.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Periodic {
    /// Per axis: (lo, hi) when periodic.
    span: [Option<(f64, f64)>; 3],
}

/// Axis names, for messages.
pub const AXES: [&str; 3] = ["x", "y", "z"];

impl Periodic {
    /// Whether any axis is periodic.
    #[inline(always)]
    pub fn active(&self) -> bool {
        self.span.iter().any(Option::is_some)
    }

    /// The span (lo, hi) of `axis` (0, 1, 2) when it is periodic.
    pub fn span(&self, axis: usize) -> Option<(f64, f64)> {
        self.span.get(axis).copied().flatten()
    }

    /// Makes `axis` periodic over [lo, hi) (`None`: not periodic). Refused unless the axis is
    /// 0, 1 or 2 and lo < hi, both finite.
    pub fn set(&mut self, axis: usize, span: Option<(f64, f64)>) -> Result<()> {
        if axis > 2 {
            return Err(DemError::param("axis", axis, "must be 0, 1 or 2 (x, y or z)"));
        }
        if let Some((lo, hi)) = span {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(DemError::param("periodic", format!("{} in [{lo}, {hi})", AXES[axis]), "needs finite lo < hi"));
            }
        }
        self.span[axis] = span;
        Ok(())
    }

    /// The period L of each axis (0 where not periodic).
    pub fn lengths(&self) -> Vec3 {
        Vec3::from_fn(|k, _| self.span[k].map_or(0.0, |(lo, hi)| hi - lo))
    }

    /// The image of `xj` nearest `xi` (`xj` itself along the axes that are not periodic). Exact
    /// for a pair whose separation is under half a period once taken across the boundary, and
    /// for particles at most a period outside the span (positions are wrapped every step).
    #[inline(always)]
    pub fn image(&self, xi: &Vec3, xj: &Vec3) -> Vec3 {
        let mut x = *xj;
        for k in 0..3 {
            if let Some((lo, hi)) = self.span[k] {
                let l = hi - lo;
                let d = x[k] - xi[k];
                if d > 0.5 * l {
                    x[k] -= l;
                } else if d < -0.5 * l {
                    x[k] += l;
                }
            }
        }
        x
    }

    /// Brings `x` into the span along every periodic axis, counting the periods crossed into
    /// `image` (up when it left through hi). Returns whether it moved. Non-finite coordinates are
    /// left as they are (the step reports them).
    #[inline]
    pub fn wrap(&self, x: &mut Vec3, image: &mut [i32; 3]) -> bool {
        let mut moved = false;
        for k in 0..3 {
            if let Some((lo, hi)) = self.span[k] {
                if !x[k].is_finite() || (x[k] >= lo && x[k] < hi) {
                    continue;
                }
                let l = hi - lo;
                // One period per step is the usual case; a particle placed far outside is
                // brought back in one go.
                let n = ((x[k] - lo) / l).floor();
                x[k] -= n * l;
                // (Rounding can leave x at hi exactly: that belongs to the next period.)
                if x[k] >= hi {
                    x[k] -= l;
                }
                if x[k] < lo {
                    x[k] = lo;
                }
                image[k] = image[k].saturating_add(n as i32);
                moved = true;
            }
        }
        moved
    }

    /// The shift of each copy of a particle at `x` that the neighbour search needs, into `out`
    /// (cleared): along each periodic axis, +L if `x` is within `cut` of lo, −L if within `cut`
    /// of hi, every combination of those but no shift at all.
    pub(crate) fn shifts(&self, x: &Vec3, cut: &Vec3, out: &mut Vec<Vec3>) {
        out.clear();
        out.push(Vec3::zeros());
        for k in 0..3 {
            let Some((lo, hi)) = self.span[k] else { continue };
            let l = hi - lo;
            let mut along = [0.0f64; 2];
            let mut m = 0;
            if x[k] < lo + cut[k] {
                along[m] = l;
                m += 1;
            }
            if x[k] >= hi - cut[k] {
                along[m] = -l;
                m += 1;
            }
            let base = out.len();
            for s in &along[..m] {
                for b in 0..base {
                    let mut v = out[b];
                    v[k] += s;
                    out.push(v);
                }
            }
        }
        out.remove(0);
    }

    /// Refuses a period no more than twice `reach` (the longest pair reach plus how far a
    /// particle may lie outside the span): the nearest image would not be unique.
    pub(crate) fn check_reach(&self, cut: &Vec3) -> Result<()> {
        for k in 0..3 {
            if let Some((lo, hi)) = self.span[k] {
                if hi - lo <= 2.0 * cut[k] {
                    return Err(DemError::param(
                        "periodic",
                        format!("{} in [{lo}, {hi})", AXES[k]),
                        format!(
                            "the period {:.4e} m must exceed twice the neighbour reach {:.4e} m (two radii of the largest particle plus the skin): \
                             lengthen it or make the skin smaller",
                            hi - lo,
                            cut[k]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slab() -> Periodic {
        let mut p = Periodic::default();
        p.set(1, Some((-0.08, 0.08))).unwrap();
        p
    }

    #[test]
    fn nearest_image_and_wrap() {
        let p = slab();
        assert!(p.active() && !Periodic::default().active());
        let (a, b) = (Vec3::new(0.0, 0.075, 0.0), Vec3::new(0.0, -0.075, 0.0));
        // 0.15 apart in the box, 0.01 across the boundary.
        assert!((p.image(&a, &b) - a).norm() < 0.0100001);
        assert_eq!(p.image(&a, &Vec3::new(0.3, 0.07, 9.0)), Vec3::new(0.3, 0.07, 9.0));
        let mut x = Vec3::new(1.0, 0.0801, 2.0);
        let mut img = [0; 3];
        assert!(p.wrap(&mut x, &mut img));
        assert!((x.y - (-0.0799)).abs() < 1e-15 && img == [0, 1, 0]);
        let mut far = Vec3::new(0.0, -0.5, 0.0);
        p.wrap(&mut far, &mut img);
        // −0.5 = −0.02 − 3 periods.
        assert!((far.y + 0.02).abs() < 1e-12 && img[1] == -2, "{far:?} {img:?}");
        assert!(!p.wrap(&mut Vec3::new(0.0, 0.0, 0.0), &mut img));
    }

    #[test]
    fn shifts_cover_corners_once() {
        let mut p = Periodic::default();
        p.set(0, Some((0.0, 1.0))).unwrap();
        p.set(1, Some((0.0, 1.0))).unwrap();
        let mut out = Vec::new();
        // Near the lower x and the upper y boundary: +x, −y and their sum.
        p.shifts(&Vec3::new(0.05, 0.97, 0.5), &Vec3::repeat(0.1), &mut out);
        assert_eq!(out, vec![Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0)]);
        p.shifts(&Vec3::new(0.5, 0.5, 0.5), &Vec3::repeat(0.1), &mut out);
        assert!(out.is_empty());
        assert!(p.check_reach(&Vec3::repeat(0.5)).is_err() && p.check_reach(&Vec3::repeat(0.49)).is_ok());
        assert!(p.set(3, None).is_err() && p.set(0, Some((1.0, 1.0))).is_err());
    }
}
