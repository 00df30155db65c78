//! The rolling spring-slider core shared by models `E` and `F`.
//!
//! v_roll = R_r ω_r × n; ξ_r ← ξ_r projected into the tangent plane; ξ_r += v_roll Δt;
//! F_r = −k_roll ξ_r − γ_roll v_roll; if ‖F_r‖ > μ_r F_N: F_r ← μ_r F_N F_r/‖F_r‖ and
//! ξ_r ← −(F_r + γ_roll v_roll)/k_roll. Torque M = R_r n × F_r on i, −M on j.
//! Units: k_roll N/m, γ_roll N·s/m, ξ_r m, F_r N.

use super::epsd::HasUnit;
use super::{MuUnit, RollingInput, RollingTorque};
use crate::math::Vec3;
use crate::real::{rotate_into_plane, Coef, Mask, Real, Vector};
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

impl HasUnit for SliderParams {
    fn unit(&self) -> MuUnit {
        self.unit
    }
}

/// One spring-slider update of each lane's rolling displacement `xi_r`, with a dashpot
/// (`DASHPOT`, model F: γ_roll, or 2 η_r √(m* k_roll)) or without (model E).
#[inline(always)]
pub fn update<T: Real, const DASHPOT: bool>(p: &Coef<'_, T, SliderParams>, c: &RollingInput<T>, xi_r: &mut T::V) -> RollingTorque<T> {
    let n = c.normal;
    let v_roll = c.relative_rolling().cross(&n).scale(c.radius);
    let k = T::select(p.mask(|q| q.k_roll.is_some()), p.num(|q| q.k_roll.unwrap_or(0.0)), c.tangential_stiffness);
    let g = if DASHPOT {
        T::select(p.mask(|q| q.gamma_roll.is_some()), p.num(|q| q.gamma_roll.unwrap_or(0.0)), p.num(|q| 2.0 * q.eta_r) * (c.mass * k).sqrt())
    } else {
        T::splat(0.0)
    };
    let mut xi = rotate_into_plane::<T>(xi_r, &n) + v_roll.scale(c.dt);
    let mut f = -xi.scale(k) - v_roll.scale(g);
    // μ_r F_N, or μ_r F_N / R_r with μ_r a length.
    let per = p.num(|q| q.mu_r) * c.normal_load;
    let cap = match p.one {
        Some(q) if q.unit == MuUnit::Length => per / c.radius,
        Some(_) => per,
        None => T::select(p.mask(|q| q.unit == MuUnit::Length), per / c.radius, per),
    };
    let f2 = f.norm_squared();
    let slid = f2.gt(cap * cap);
    if slid.any() {
        let zero = T::splat(0.0);
        let scaled = f.scale(T::select(f2.gt(zero), cap / f2.sqrt(), zero));
        let back = T::V::select(k.gt(zero), (-(scaled + v_roll.scale(g))).div(k), T::V::zeros());
        f = T::V::select(slid, scaled, f);
        xi = T::V::select(slid, back, xi);
    }
    *xi_r = xi;
    RollingTorque::pair(n.cross(&f).scale(c.radius))
}

/// Elastic energy of the rolling displacement: ½ k_roll |ξ_r|², J.
#[inline(always)]
pub fn spring_energy(p: &SliderParams, c: &RollingInput, h: &SliderHistory) -> f64 {
    0.5 * p.k_roll.unwrap_or(c.tangential_stiffness) * h.spring.norm_squared()
}
