//! The elastic-plastic spring-dashpot (EPSD) core shared by models `C` and `C-modified`.
//!
//! M_k ← M_k projected into the tangent plane; M_k += −k_r ω_r Δt; if ‖M_k‖ ≥ M_m the spring is
//! fully mobilised: M_k ← M_m M_k/‖M_k‖ and no dashpot; otherwise M_d = −C_r ω_r.
//! M = M_k + M_d. Units: k_r N·m/rad, M_m N·m, C_r N·m·s/rad, ω_r rad/s, Δt s.

use super::MuUnit;
use crate::math::Vec3;
use crate::real::{rotate_into_plane, Coef, Mask, Real, Vector};
/// How the rolling stiffness k_r is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum RollingStiffness {
    /// The seed paper's: k_r = 2 J_n R_r F_N (N·m/rad).
    #[default]
    Seed,
    /// Ai et al. (2011), LIGGGHTS `epsd`: k_r = 2.25 k_n μ_r² R_r², k_n = F_el/δ (2.25 k_n μ_r²
    /// with μ_r a length: the radius that stays is the one μ_r multiplies, none).
    Ai2011,
    /// Iwashita & Oda (1998), LIGGGHTS `epsd2`: k_r = S_t R_r².
    Iwashita,
}

impl RollingStiffness {
    /// The names users type.
    pub const KEYS: &'static [&'static str] = &["seed", "ai2011", "iwashita"];

    /// k_r of one contact by this rule (`p`'s other coefficients) for radius `r` (R_r, or R_p
    /// for C-modified), N·m/rad.
    #[inline(always)]
    pub fn k_r(&self, p: &EpsdParams, r: f64, normal_load: f64, k_n: f64, s_t: f64) -> f64 {
        k_r(&Coef::of(&EpsdParams { stiffness: *self, ..*p }), r, normal_load, k_n, s_t)
    }
}

/// k_r of each lane's contact for radius `r` (R_r, or R_p for C-modified), N·m/rad. Lanes of
/// different rules each get their own (all are computed then).
#[inline(always)]
pub fn k_r<T: Real>(p: &Coef<'_, T, EpsdParams>, r: T, normal_load: T, k_n: T, s_t: T) -> T {
    match p.one {
        Some(q) => k_r_by(q.stiffness, p, r, normal_load, k_n, s_t),
        None => {
            let (seed, ai) = (p.mask(|q| q.stiffness == RollingStiffness::Seed), p.mask(|q| q.stiffness == RollingStiffness::Ai2011));
            let by_seed = k_r_by(RollingStiffness::Seed, p, r, normal_load, k_n, s_t);
            let by_ai = k_r_by(RollingStiffness::Ai2011, p, r, normal_load, k_n, s_t);
            let by_iwashita = k_r_by(RollingStiffness::Iwashita, p, r, normal_load, k_n, s_t);
            T::select(seed, by_seed, T::select(ai, by_ai, by_iwashita))
        }
    }
}

/// k_r of each lane by rule `s`.
///
/// (A function, not a closure: everything the force loop's vector copy calls must be inlined
/// into it, and a closure is not always.)
#[inline(always)]
fn k_r_by<T: Real>(s: RollingStiffness, p: &Coef<'_, T, EpsdParams>, r: T, normal_load: T, k_n: T, s_t: T) -> T {
    match s {
        RollingStiffness::Seed => p.num(|q| 2.0 * q.j_n) * r * normal_load,
        RollingStiffness::Ai2011 => {
            let a = arm(p, r);
            let mu = p.num(|q| q.mu_r);
            T::splat(2.25) * k_n * mu * mu * a * a
        }
        RollingStiffness::Iwashita => s_t * r * r,
    }
}

/// The radius μ_r multiplies in each lane: `r`, or 1 where μ_r is a length
/// ([`MuUnit::arm_radius`]).
#[inline(always)]
pub fn arm<T: Real, X: HasUnit>(p: &Coef<'_, T, X>, r: T) -> T {
    match p.one {
        Some(q) if q.unit() == MuUnit::Length => T::splat(1.0),
        Some(_) => r,
        None => T::select(p.mask(|q| q.unit() == MuUnit::Length), T::splat(1.0), r),
    }
}

/// Coefficients that say what their μ_r multiplies.
pub trait HasUnit {
    /// The reading of μ_r.
    fn unit(&self) -> MuUnit;
}

impl HasUnit for EpsdParams {
    fn unit(&self) -> MuUnit {
        self.unit
    }
}

/// Coefficients of models C and C-modified.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpsdParams {
    /// μ_r, dimensionless.
    pub mu_r: f64,
    /// Viscous damping ratio η_r, dimensionless (default 0.3, the seed's).
    pub eta_r: f64,
    /// J_n, dimensionless (default 0.4, the seed's; used by `stiffness = seed`).
    pub j_n: f64,
    /// Rolling-stiffness rule.
    pub stiffness: RollingStiffness,
    /// What μ_r multiplies (the cap μ_r R F_N, or μ_r F_N with μ_r in m).
    pub unit: MuUnit,
}

/// Spring torque of one EPSD spring, N·m (global frame, tangent plane).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EpsdHistory {
    /// M_k, N·m.
    pub spring: Vec3,
}

/// One EPSD update of each lane's spring `mk`: returns the torque (the root only if some
/// lane's spring is fully mobilised).
#[inline(always)]
pub fn update<T: Real>(mk: &mut T::V, n: &T::V, omega_r: &T::V, k_r: T, m_max: T, c_r: T, dt: T) -> T::V {
    let mut m = rotate_into_plane::<T>(mk, n) - omega_r.scale(k_r * dt);
    let len2 = m.norm_squared();
    // Capped where len ≥ m_max ⟺ len² ≥ m_max² (m_max ≥ 0).
    let capped = len2.ge(m_max * m_max);
    let mut torque = m - omega_r.scale(c_r);
    if capped.any() {
        let len = len2.sqrt();
        m = T::V::select(capped, m.scale(T::select(len.gt(T::splat(0.0)), m_max / len, T::splat(0.0))), m);
        torque = T::V::select(capped, m, torque);
    }
    *mk = m;
    torque
}

/// Elastic energy of a spring torque M_k of stiffness k_r: |M_k|²/(2 k_r), J (0 when k_r = 0).
#[inline(always)]
pub fn spring_energy(h: &EpsdHistory, k_r: f64) -> f64 {
    if k_r > 0.0 {
        0.5 * h.spring.norm_squared() / k_r
    } else {
        0.0
    }
}
