//! Model C-modified — the seed paper's EPSD with each particle's own quantities
//! (Nematollahi et al. 2020).
//!
//! For each particle p of the contact separately: ω_p,r = rolling part of ω_p (at a wall,
//! ω_i − ω_wall); k_r,p from the stiffness rule with R_p (`seed`: 2 J_n R_p F_N);
//! M_m,p = μ_r R_p F_N; C_r,p = 2 η_r √(I_p k_r,p) with I_p = (2/5) m_p R_p²; the EPSD update of
//! EPSD core (`epsd.rs`) on its own spring M_k,p. Each torque acts on its own particle only: there is
//! no reaction torque.
//!
//! Parameters: as model C (μ_r, η_r = 0.3, J_n = 0.4, `stiffness`). History: two spring torques
//! (N·m, tangent plane), one per particle. Note: two spheres rotating together as one rigid
//! body *are* resisted (each particle's own ω is non-zero), unlike models A, B, C, E, F.

use super::epsd::{self, EpsdHistory, EpsdParams};
use super::{rolling_part, RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque};
use crate::math::Vec3;

/// Marker of model C-modified.
#[derive(Debug, Clone, Copy)]
pub struct TypeCModified;

/// The two springs of a C-modified contact.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct EpsdPairHistory {
    /// Spring of particle i.
    pub i: EpsdHistory,
    /// Spring of particle j (unused at walls).
    pub j: EpsdHistory,
}

#[inline(always)]
fn own(p: &EpsdParams, c: &RollingInput, h: &mut EpsdHistory, omega: &Vec3, r: f64, m: f64) -> Vec3 {
    let k_r = p.stiffness.k_r(p, r, c.normal_load, c.normal_stiffness, c.tangential_stiffness);
    let inertia = 0.4 * m * r * r;
    let c_r = if p.eta_r == 0.0 { 0.0 } else { 2.0 * p.eta_r * (inertia * k_r).sqrt() };
    epsd::update(h, &c.normal, &rolling_part(omega, &c.normal), k_r, p.mu_r * p.unit.arm_radius(r) * c.normal_load, c_r, c.dt)
}

impl RollingModel for TypeCModified {
    rolling_boilerplate!(CModified, EpsdParams, EpsdPair(EpsdPairHistory));
    #[inline(always)]
    fn torque(p: &EpsdParams, c: &RollingInput, h: &mut EpsdPairHistory) -> RollingTorque {
        if c.wall {
            let w = c.omega_i - c.omega_j;
            return RollingTorque { on_i: own(p, c, &mut h.i, &w, c.radius_i, c.mass_i), on_j: Vec3::zeros() };
        }
        RollingTorque { on_i: own(p, c, &mut h.i, &c.omega_i, c.radius_i, c.mass_i), on_j: own(p, c, &mut h.j, &c.omega_j, c.radius_j, c.mass_j) }
    }
    #[inline(always)]
    fn stored_energy(p: &EpsdParams, c: &RollingInput, h: &EpsdPairHistory) -> f64 {
        let k = |r: f64| p.stiffness.k_r(p, r, c.normal_load, c.normal_stiffness, c.tangential_stiffness);
        let on_i = epsd::spring_energy(&h.i, k(c.radius_i));
        if c.wall {
            on_i
        } else {
            on_i + epsd::spring_energy(&h.j, k(c.radius_j))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::MuUnit;
    use super::super::RollingStiffness;
    use super::*;

    const P: EpsdParams = EpsdParams { mu_r: 0.1, eta_r: 0.0, j_n: 0.4, stiffness: RollingStiffness::Seed, unit: MuUnit::PerRadius };

    #[test]
    fn common() {
        common_checks::<TypeCModified>(&P);
        common_checks::<TypeCModified>(&EpsdParams { eta_r: 0.3, ..P });
    }

    #[test]
    fn each_particle_uses_its_own_radius_and_there_is_no_reaction() {
        // Particle j twice as large, rolling; i still. Only j gets a torque, capped at μ_r R_j F_N.
        let mut c = pair_input(Vec3::zeros(), Vec3::new(0.0, 1.0, 0.0), 1e-2);
        c.bodies.radius_j = 0.01;
        c.bodies.mass_j *= 8.0;
        let mut h = EpsdPairHistory::default();
        let mut t = RollingTorque::default();
        for _ in 0..1000 {
            t = TypeCModified::torque(&P, &c, &mut h);
        }
        assert_eq!(t.on_i, Vec3::zeros(), "no reaction on i");
        assert!((t.on_j.y + 0.1 * 0.01 * 1.0).abs() < 1e-15, "plateau μ_r R_j F_N: {:?}", t.on_j);
    }

    #[test]
    fn rigid_co_rotation_is_resisted() {
        let w = Vec3::new(0.0, 4.0, 0.0);
        let t = once::<TypeCModified>(&P, &pair_input(w, w, 1e-5));
        assert!(t.on_i.y < 0.0 && t.on_j.y < 0.0, "both particles are slowed: {t:?}");
    }

    #[test]
    fn at_a_wall_the_wall_spin_is_subtracted() {
        let w = Vec3::new(0.0, 4.0, 0.0);
        let mut c = pair_input(w, w, 1e-5);
        c.bodies.wall = true;
        assert_eq!(once::<TypeCModified>(&P, &c), RollingTorque::default());
    }
}
