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
use super::{rolling_part, RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque, Springs};
use crate::real::{Coef, Mask, Real, Vector};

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

impl Springs for EpsdPairHistory {
    type Regs<T: Real> = [T::V; 2];
    #[inline(always)]
    fn gather<T: Real>(h: T::Arr<&EpsdPairHistory>) -> [T::V; 2] {
        [T::gather(T::arr(|l| &h[l].i.spring)), T::gather(T::arr(|l| &h[l].j.spring))]
    }
    #[inline(always)]
    fn scatter<T: Real>([i, j]: [T::V; 2], h: &mut T::Arr<&mut EpsdPairHistory>) {
        T::scatter(i, T::project(h, |h| &mut h.i.spring));
        T::scatter(j, T::project(h, |h| &mut h.j.spring));
    }
}

/// The torque on one particle of each lane's contact: its own angular velocity `omega`,
/// radius `r` and mass `m`, its own spring `mk`.
#[inline(always)]
fn own<T: Real>(p: &Coef<'_, T, EpsdParams>, c: &RollingInput<T>, mk: &mut T::V, omega: &T::V, r: T, m: T) -> T::V {
    let k_r = epsd::k_r(p, r, c.normal_load, c.normal_stiffness, c.tangential_stiffness);
    let inertia = T::splat(0.4) * m * r * r;
    let eta_r = p.num(|q| q.eta_r);
    let no_dashpot = eta_r.eq(T::splat(0.0));
    let c_r = if no_dashpot.not().any() { T::select(no_dashpot, T::splat(0.0), T::splat(2.0) * eta_r * (inertia * k_r).sqrt()) } else { T::splat(0.0) };
    let m_max = p.num(|q| q.mu_r) * epsd::arm(p, r) * c.normal_load;
    epsd::update(mk, &c.normal, &rolling_part::<T>(omega, &c.normal), k_r, m_max, c_r, c.dt)
}

impl RollingModel for TypeCModified {
    rolling_boilerplate!(CModified, EpsdParams, EpsdPair(EpsdPairHistory));
    #[inline(always)]
    fn law<T: Real>(p: &Coef<'_, T, EpsdParams>, c: &RollingInput<T>, [hi, hj]: &mut [T::V; 2]) -> RollingTorque<T> {
        if c.wall {
            let w = c.omega_i - c.omega_j;
            return RollingTorque { on_i: own(p, c, hi, &w, c.radius_i, c.mass_i), on_j: T::V::zeros() };
        }
        RollingTorque { on_i: own(p, c, hi, &c.omega_i, c.radius_i, c.mass_i), on_j: own(p, c, hj, &c.omega_j, c.radius_j, c.mass_j) }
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
