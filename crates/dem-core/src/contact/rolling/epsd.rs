//! The elastic-plastic spring-dashpot (EPSD) core shared by models `C` and `C-modified`.
//!
//! M_k ← M_k projected into the tangent plane; M_k += −k_r ω_r Δt; if ‖M_k‖ ≥ M_m the spring is
//! fully mobilised: M_k ← M_m M_k/‖M_k‖ and no dashpot; otherwise M_d = −C_r ω_r.
//! M = M_k + M_d. Units: k_r N·m/rad, M_m N·m, C_r N·m·s/rad, ω_r rad/s, Δt s.

use super::{in_plane, MuUnit};
use crate::contact::lanes::{self, Simd, F, V, W};
use crate::math::Vec3;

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

    /// k_r for radius `r` (R_r, or R_p for C-modified), N·m/rad.
    #[inline(always)]
    pub fn k_r(&self, p: &EpsdParams, r: f64, normal_load: f64, k_n: f64, s_t: f64) -> f64 {
        match self {
            RollingStiffness::Seed => 2.0 * p.j_n * r * normal_load,
            RollingStiffness::Ai2011 => {
                let a = p.unit.arm_radius(r);
                2.25 * k_n * p.mu_r * p.mu_r * a * a
            }
            RollingStiffness::Iwashita => s_t * r * r,
        }
    }

    /// [`RollingStiffness::k_r`] of `N` contacts of the same parameters (the same bits).
    #[inline(always)]
    pub fn k_r_lanes<const N: usize>(&self, p: &EpsdParams, r: F<N>, normal_load: F<N>, k_n: F<N>, s_t: F<N>) -> F<N>
    where
        W<N>: Simd<N>,
    {
        match self {
            RollingStiffness::Seed => F::splat(2.0 * p.j_n) * r * normal_load,
            RollingStiffness::Ai2011 => {
                let a = if p.unit == MuUnit::Length { F::splat(1.0) } else { r };
                F::splat(2.25) * k_n * F::splat(p.mu_r) * F::splat(p.mu_r) * a * a
            }
            RollingStiffness::Iwashita => s_t * r * r,
        }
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

/// One EPSD update: returns the torque and updates the spring.
#[inline(always)]
pub fn update(h: &mut EpsdHistory, n: &Vec3, omega_r: &Vec3, k_r: f64, m_max: f64, c_r: f64, dt: f64) -> Vec3 {
    let mut mk = in_plane(&h.spring, n) - omega_r * (k_r * dt);
    let len2 = mk.norm_squared();
    // The root only for a capped spring (m_max ≥ 0, so len ≥ m_max ⟺ len² ≥ m_max²).
    let torque = if len2 >= m_max * m_max {
        let len = len2.sqrt();
        mk *= if len > 0.0 { m_max / len } else { 0.0 };
        mk
    } else {
        mk - omega_r * c_r
    };
    h.spring = mk;
    torque
}

/// [`update`] of `N` springs side by side (the same bits in each lane; the root only if some
/// lane's spring is fully mobilised).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn update_lanes<const N: usize>(
    prev: [&EpsdHistory; N],
    next: &mut [&mut EpsdHistory; N],
    n: &V<N>,
    omega_r: &V<N>,
    k_r: F<N>,
    m_max: F<N>,
    c_r: F<N>,
    dt: F<N>,
) -> V<N>
where
    W<N>: Simd<N>,
{
    let spring = V::gather(std::array::from_fn(|l| &prev[l].spring));
    let mut mk = lanes::rotate_into_plane(&spring, n) - omega_r.scale(k_r * dt);
    let len2 = mk.norm_squared();
    let capped = len2.ge(m_max * m_max);
    let mut torque = mk - omega_r.scale(c_r);
    if capped.any() {
        let len = len2.sqrt();
        mk = capped.select3(mk.scale(len.gt(F::splat(0.0)).select(m_max / len, F::splat(0.0))), mk);
        torque = capped.select3(mk, torque);
    }
    mk.store(next.each_mut().map(|h| &mut h.spring));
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
