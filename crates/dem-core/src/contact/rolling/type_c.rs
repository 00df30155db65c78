//! Model C — elastic-plastic spring-dashpot (EPSD; Iwashita & Oda 1998, Ai et al. 2011,
//! LIGGGHTS `epsd`/`epsd2`).
//!
//! M_k += −k_r ω_r Δt, capped at M_m = μ_r R_r F_N (full mobilisation); M_d = −C_r ω_r only while
//! ‖M_k‖ < M_m; C_r = 2 η_r √(I_r k_r) with I_r = [1/(I_i + m_i R_i²) + 1/(I_j + m_j R_j²)]⁻¹
//! (at a wall I_i + m_i R_i²). M = M_k + M_d on i, −M on j.
//!
//! Parameters: μ_r (dimensionless, required), η_r (dimensionless, default 0.3), J_n
//! (dimensionless, default 0.4, for `stiffness = seed`), `stiffness`: `seed` k_r = 2 J_n R_r F_N
//! (default), `ai2011` k_r = 2.25 k_n μ_r² R_r², `iwashita` k_r = S_t R_r² (N·m/rad).
//! History: the spring torque M_k (N·m, tangent plane). Source: SPEC §5; the seed paper eq. 6–10.

use super::epsd::{self, EpsdHistory, EpsdParams};
use super::{RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque};
use crate::real::{Coef, Mask, Real};

/// Marker of model C.
#[derive(Debug, Clone, Copy)]
pub struct TypeC;

impl RollingModel for TypeC {
    rolling_boilerplate!(C, EpsdParams, Epsd(EpsdHistory));
    #[inline(always)]
    fn law<T: Real>(p: &Coef<'_, T, EpsdParams>, c: &RollingInput<T>, h: &mut T::V) -> RollingTorque<T> {
        let k_r = epsd::k_r(p, c.radius, c.normal_load, c.normal_stiffness, c.tangential_stiffness);
        // The dashpot (skipped when η_r = 0, as in LIGGGHTS' epsd2).
        let eta_r = p.num(|q| q.eta_r);
        let no_dashpot = eta_r.eq(T::splat(0.0));
        let c_r = if no_dashpot.not().any() {
            let one = T::splat(1.0);
            let inv_i = one / (c.inertia_i + c.mass_i * c.radius_i * c.radius_i) + one / (c.inertia_j + c.mass_j * c.radius_j * c.radius_j);
            T::select(no_dashpot, T::splat(0.0), T::splat(2.0) * eta_r * (k_r / inv_i).sqrt())
        } else {
            T::splat(0.0)
        };
        let m_max = p.num(|q| q.mu_r) * epsd::arm(p, c.radius) * c.normal_load;
        RollingTorque::pair(epsd::update(h, &c.normal, &c.relative_rolling(), k_r, m_max, c_r, c.dt))
    }
    #[inline(always)]
    fn stored_energy(p: &EpsdParams, c: &RollingInput, h: &EpsdHistory) -> f64 {
        epsd::spring_energy(h, p.stiffness.k_r(p, c.radius, c.normal_load, c.normal_stiffness, c.tangential_stiffness))
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::MuUnit;
    use super::super::RollingStiffness;
    use super::*;
    use crate::Vec3;

    const P: EpsdParams = EpsdParams { mu_r: 0.1, eta_r: 0.0, j_n: 0.4, stiffness: RollingStiffness::Seed, unit: MuUnit::PerRadius };

    #[test]
    fn common() {
        common_checks::<TypeC>(&P);
        common_checks::<TypeC>(&EpsdParams { eta_r: 0.3, ..P });
    }

    #[test]
    fn spring_then_plateau_then_elastic_unloading() {
        // k_r = 2 J_n R_r F_N = 2·0.4·0.0025·1 = 0.002 N·m/rad; M_m = μ_r R_r F_N = 2.5e-4 N·m,
        // reached after a rolling angle M_m/k_r = 0.125 rad.
        let (k_r, m_max, w, dt) = (0.002, 2.5e-4, 1.0, 1e-3);
        let input = pair_input(Vec3::new(w, 0.0, 0.0), Vec3::zeros(), dt);
        let mut h = EpsdHistory::default();
        for step in 1..=300 {
            let t = TypeC::torque(&P, &input, &mut h);
            let angle = step as f64 * w * dt;
            let expected = -(k_r * angle).min(m_max);
            assert!((t.on_i.x - expected).abs() < 1e-15, "step {step}: {} vs {expected}", t.on_i.x);
        }
        // Reverse: unloads along the spring slope from the plateau, elastic (no jump).
        let back = pair_input(Vec3::new(-w, 0.0, 0.0), Vec3::zeros(), dt);
        for step in 1..=50 {
            let t = TypeC::torque(&P, &back, &mut h);
            let expected = -m_max + k_r * step as f64 * w * dt;
            assert!((t.on_i.x - expected).abs() < 1e-15, "unloading step {step}");
        }
    }

    #[test]
    fn dashpot_acts_only_below_full_mobilisation() {
        let p = EpsdParams { eta_r: 0.3, ..P };
        let input = pair_input(Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), 1e-3);
        let mut h = EpsdHistory::default();
        let first = TypeC::torque(&p, &input, &mut h);
        assert!(first.on_i.x < h.spring.x, "dashpot adds to the spring before mobilisation");
        for _ in 0..300 {
            TypeC::torque(&p, &input, &mut h);
        }
        let late = TypeC::torque(&p, &input, &mut h);
        assert!((late.on_i.x + 2.5e-4).abs() < 1e-15, "plateau is the cap alone");
    }

    #[test]
    fn stiffness_options() {
        let c = pair_input(Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), 1e-5);
        let ai = RollingStiffness::Ai2011.k_r(&P, c.radius, c.normal_load, c.normal_stiffness, c.tangential_stiffness);
        assert!((ai - 2.25 * 1e4 * 0.01 * 0.0025 * 0.0025).abs() < 1e-15);
        let iw = RollingStiffness::Iwashita.k_r(&P, c.radius, c.normal_load, c.normal_stiffness, c.tangential_stiffness);
        assert!((iw - 8e3 * 0.0025 * 0.0025).abs() < 1e-15);
    }

    #[test]
    fn rigid_co_rotation_gives_no_torque() {
        let w = Vec3::new(2.0, 5.0, 0.0);
        assert_eq!(once::<TypeC>(&P, &pair_input(w, w, 1e-5)), RollingTorque::default());
    }
}
