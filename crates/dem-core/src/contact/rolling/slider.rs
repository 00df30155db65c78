//! The rolling spring-slider core shared by models `E` and `F`.
//!
//! v_roll = R_r ω_r × n; ξ_r ← ξ_r projected into the tangent plane; ξ_r += v_roll Δt;
//! F_r = −k_roll ξ_r − γ_roll v_roll; if ‖F_r‖ > μ_r F_N: F_r ← μ_r F_N F_r/‖F_r‖ and
//! ξ_r ← −(F_r + γ_roll v_roll)/k_roll. Torque M = R_r n × F_r on i, −M on j.
//! Units: k_roll N/m, γ_roll N·s/m, ξ_r m, F_r N.

use super::{in_plane, MuUnit, RollingInput, RollingTorque};
use crate::math::Vec3;

/// Coefficients of models E and F.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SliderParams {
    /// μ_r, dimensionless.
    pub mu_r: f64,
    /// k_roll, N/m; `None` = the contact's tangential stiffness S_t.
    pub k_roll: Option<f64>,
    /// γ_roll, N·s/m; `None` = 2 η_r √(m* k_roll) (model F only; E has no dashpot).
    pub gamma_roll: Option<f64>,
    /// η_r for the default γ_roll, dimensionless.
    pub eta_r: f64,
    /// What μ_r multiplies: the force cap μ_r F_N (torque μ_r R_r F_N), or μ_r F_N / R_r with
    /// μ_r in m (torque cap μ_r F_N).
    pub unit: MuUnit,
}

/// Rolling displacement of a contact, m (global frame, tangent plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SliderHistory {
    /// ξ_r, m.
    pub spring: Vec3,
}

/// One spring-slider update with dashpot coefficient `gamma` (0 for E).
#[inline(always)]
pub fn update(p: &SliderParams, c: &RollingInput, h: &mut SliderHistory, gamma: impl Fn(f64) -> f64) -> RollingTorque {
    let n = c.normal;
    let v_roll = c.relative_rolling().cross(&n) * c.radius;
    let k = p.k_roll.unwrap_or(c.tangential_stiffness);
    let g = gamma(k);
    let mut xi = in_plane(&h.spring, &n) + v_roll * c.dt;
    let mut f = -xi * k - v_roll * g;
    let cap = match p.unit {
        MuUnit::PerRadius => p.mu_r * c.normal_load,
        MuUnit::Length => p.mu_r * c.normal_load / c.radius,
    };
    let f2 = f.norm_squared();
    if f2 > cap * cap {
        f *= if f2 > 0.0 { cap / f2.sqrt() } else { 0.0 };
        xi = if k > 0.0 { -(f + v_roll * g) / k } else { Vec3::zeros() };
    }
    h.spring = xi;
    RollingTorque::pair(n.cross(&f) * c.radius)
}

/// Elastic energy of the rolling displacement: ½ k_roll |ξ_r|², J.
#[inline(always)]
pub fn spring_energy(p: &SliderParams, c: &RollingInput, h: &SliderHistory) -> f64 {
    0.5 * p.k_roll.unwrap_or(c.tangential_stiffness) * h.spring.norm_squared()
}
