//! Mindlin no-slip tangential spring with a Coulomb slider and a dashpot (SPEC §4; LIGGGHTS
//! `tangential history`).
//!
//! Each step: ξ ← ξ rotated into the current tangent plane (length kept); ξ += v_t Δt;
//! trial F_t = −S_t ξ − γ_t v_t; if |F_t| > μ_s F_N: F_t ← μ_s F_N F_t/|F_t| and
//! ξ ← −(F_t + γ_t v_t)/S_t.
//!
//! Parameters: S_t (N/m) and γ_t (N·s/m) from the normal model, μ_s (dimensionless),
//! F_N = max(0, F_n) in N. History: [`TangentialHistory`], the spring elongation ξ in m, stored
//! in the global frame, lying in the tangent plane, for the particle with the smaller id as i.

use crate::math::Vec3;
use crate::real::{rotate_into_plane, Mask, Real, Vector};

/// Per-contact tangential spring: elongation ξ in metres (global frame, tangent plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TangentialHistory {
    /// ξ, m.
    pub spring: Vec3,
}

/// One evaluation of the tangential force (of a contact, or one per lane).
#[derive(Debug, Clone, Copy)]
pub struct TangentialInput<T: Real = f64> {
    /// Unit normal n (from j to i).
    pub normal: T::V,
    /// Tangential relative velocity v_t at the contact point, m/s.
    pub velocity: T::V,
    /// S_t, N/m.
    pub stiffness: T,
    /// γ_t ≥ 0, N·s/m.
    pub damping: T,
    /// μ_s, dimensionless.
    pub friction: T,
    /// F_N ≥ 0, N.
    pub normal_load: T,
    /// Time increment that elongates the spring, s (0 when forces are re-evaluated in place).
    pub dt: T,
}

/// Updates `hist` and returns the tangential force on particle i, N.
#[inline(always)]
pub fn evaluate(hist: &mut TangentialHistory, inp: &TangentialInput) -> Vec3 {
    evaluate_detailed(hist, inp).force
}

/// What one tangential update did, for energy accounting.
#[derive(Debug, Clone, Copy)]
pub struct TangentialOutput<T: Real = f64> {
    /// Force on particle i, N.
    pub force: T::V,
    /// The spring ξ after the update, m.
    pub spring: T::V,
    /// |ξ|² of the history carried in (rotated into the plane, length kept), m².
    pub loaded_sq: T,
    /// Whether the Coulomb slider acted.
    pub slipped: T::Mask,
}

/// [`evaluate`], also returning the spring lengths the energy ledger needs.
#[inline(always)]
pub fn evaluate_detailed(hist: &mut TangentialHistory, inp: &TangentialInput) -> TangentialOutput {
    let out = update(&hist.spring, inp);
    hist.spring = out.spring;
    out
}

/// The Mindlin update of the spring `spring` (one per lane). The spring force is always −S_t ξ
/// (after the update) and the dashpot −γ_t v_t; the slider shortens ξ (the root only if some
/// lane slides).
#[inline(always)]
pub fn update<T: Real>(spring: &T::V, inp: &TangentialInput<T>) -> TangentialOutput<T> {
    let loaded = rotate_into_plane::<T>(spring, &inp.normal);
    let mut xi = loaded + inp.velocity.scale(inp.dt);
    let mut f = -xi.scale(inp.stiffness) - inp.velocity.scale(inp.damping);
    let cap = inp.friction * inp.normal_load;
    let f2 = f.norm_squared();
    let slipped = f2.gt(cap * cap);
    if slipped.any() {
        let zero = T::splat(0.0);
        let scaled = f.scale(T::select(f2.gt(zero), cap / f2.sqrt(), zero));
        let back = T::V::select(inp.stiffness.gt(zero), (-(scaled + inp.velocity.scale(inp.damping))).div(inp.stiffness), T::V::zeros());
        f = T::V::select(slipped, scaled, f);
        xi = T::V::select(slipped, back, xi);
    }
    TangentialOutput { force: f, spring: xi, loaded_sq: loaded.norm_squared(), slipped }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inp(v: Vec3, mu: f64) -> TangentialInput {
        TangentialInput { normal: Vec3::z(), velocity: v, stiffness: 1e4, damping: 0.0, friction: mu, normal_load: 10.0, dt: 1e-4 }
    }

    #[test]
    fn spring_then_coulomb_cap() {
        let mut h = TangentialHistory::default();
        let f = evaluate(&mut h, &inp(Vec3::new(1.0, 0.0, 0.0), 0.5));
        assert!((f.x + 1.0).abs() < 1e-12, "elastic: -k v dt = -1 N, got {}", f.x);
        for _ in 0..100 {
            evaluate(&mut h, &inp(Vec3::new(1.0, 0.0, 0.0), 0.5));
        }
        let f = evaluate(&mut h, &inp(Vec3::new(1.0, 0.0, 0.0), 0.5));
        assert!((f.norm() - 5.0).abs() < 1e-12, "capped at mu F_N = 5 N");
        // After the cap the spring holds exactly the capped force.
        assert!((h.spring.x * 1e4 - 5.0).abs() < 1e-9);
    }

    #[test]
    fn history_is_rotated_into_new_plane_keeping_length() {
        let mut h = TangentialHistory { spring: Vec3::new(1e-4, 0.0, 0.0) };
        let n = Vec3::new(1.0, 0.0, 1.0).normalize();
        let mut i = inp(Vec3::zeros(), 10.0);
        i.normal = n;
        evaluate(&mut h, &i);
        assert!(h.spring.dot(&n).abs() < 1e-18);
        assert!((h.spring.norm() - 1e-4).abs() < 1e-16);
    }
}
