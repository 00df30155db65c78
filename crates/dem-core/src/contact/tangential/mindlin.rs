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

use crate::math::{rotate_into_plane, Vec3};

/// Per-contact tangential spring: elongation ξ in metres (global frame, tangent plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct TangentialHistory {
    /// ξ, m.
    pub spring: Vec3,
}

/// One evaluation of the tangential force.
#[derive(Debug, Clone, Copy)]
pub struct TangentialInput {
    /// Unit normal n (from j to i).
    pub normal: Vec3,
    /// Tangential relative velocity v_t at the contact point, m/s.
    pub velocity: Vec3,
    /// S_t, N/m.
    pub stiffness: f64,
    /// γ_t ≥ 0, N·s/m.
    pub damping: f64,
    /// μ_s, dimensionless.
    pub friction: f64,
    /// F_N ≥ 0, N.
    pub normal_load: f64,
    /// Time increment that elongates the spring, s (0 when forces are re-evaluated in place).
    pub dt: f64,
}

/// Updates `hist` and returns the tangential force on particle i, N.
#[inline(always)]
pub fn evaluate(hist: &mut TangentialHistory, inp: &TangentialInput) -> Vec3 {
    evaluate_detailed(hist, inp).force
}

/// What one tangential update did, for energy accounting.
#[derive(Debug, Clone, Copy)]
pub struct TangentialOutput {
    /// Force on particle i, N.
    pub force: Vec3,
    /// |ξ|² of the history carried in (rotated into the plane, length kept), m².
    pub loaded_sq: f64,
    /// Whether the Coulomb slider acted.
    pub slipped: bool,
}

/// [`evaluate`], also returning the spring lengths the energy ledger needs. The spring force
/// is always −S_t ξ (after the update) and the dashpot −γ_t v_t; the slider shortens ξ.
#[inline(always)]
pub fn evaluate_detailed(hist: &mut TangentialHistory, inp: &TangentialInput) -> TangentialOutput {
    let loaded = rotate_into_plane(&hist.spring, &inp.normal);
    let mut xi = loaded + inp.velocity * inp.dt;
    let mut f = -xi * inp.stiffness - inp.velocity * inp.damping;
    let cap = inp.friction * inp.normal_load;
    let f2 = f.norm_squared();
    let slipped = f2 > cap * cap;
    if slipped {
        f *= if f2 > 0.0 { cap / f2.sqrt() } else { 0.0 };
        xi = if inp.stiffness > 0.0 { -(f + inp.velocity * inp.damping) / inp.stiffness } else { Vec3::zeros() };
    }
    hist.spring = xi;
    TangentialOutput { force: f, loaded_sq: loaded.norm_squared(), slipped }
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
