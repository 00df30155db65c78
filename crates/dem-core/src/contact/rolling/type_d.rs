//! Model D — individual angular velocity (Zhou et al. 1999 per-particle form; the seed's eq. 11
//! with the radius).
//!
//! For each particle p: M_p = −μ_r R_p F_N ω_p,r/‖ω_p,r‖, on p only (no reaction), with ω_p,r the
//! rolling part of p's own angular velocity (at a wall, ω_i − ω_wall).
//!
//! Parameters: μ_r (dimensionless, required). History: none. Two spheres rotating together as
//! one rigid body are resisted (each gets −μ_r R_p F_N along its own spin). Source: SPEC §5.

use super::epsd::arm;
use super::{rolling_part, FrictionParams, RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque};
use crate::real::{unit_or_zero, Coef, Real, Vector};

/// Marker of model D.
#[derive(Debug, Clone, Copy)]
pub struct TypeD;

impl RollingModel for TypeD {
    rolling_boilerplate!(D, FrictionParams, none);
    #[inline(always)]
    fn law<T: Real>(p: &Coef<'_, T, FrictionParams>, c: &RollingInput<T>, _: &mut ()) -> RollingTorque<T> {
        if c.wall {
            return RollingTorque { on_i: own(p, c, &(c.omega_i - c.omega_j), c.radius_i), on_j: T::V::zeros() };
        }
        RollingTorque { on_i: own(p, c, &c.omega_i, c.radius_i), on_j: own(p, c, &c.omega_j, c.radius_j) }
    }
}

/// The torque on one particle (of each lane's contact) spinning at `w`, of radius `r`.
///
/// (A function, not a closure: everything the force loop's vector copy calls must be inlined
/// into it, and a closure is not always.)
#[inline(always)]
fn own<T: Real>(p: &Coef<'_, T, FrictionParams>, c: &RollingInput<T>, w: &T::V, r: T) -> T::V {
    (-unit_or_zero::<T>(&rolling_part::<T>(w, &c.normal))).scale(p.num(|q| q.mu_r) * arm(p, r) * c.normal_load)
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::MuUnit;
    use super::*;

    const P: FrictionParams = FrictionParams { mu_r: 0.1, unit: MuUnit::PerRadius };

    #[test]
    fn common() {
        common_checks::<TypeD>(&P);
    }

    #[test]
    fn own_radius_no_reaction_and_independent_of_speed() {
        for w in [1e-3, 1.0, 1e3] {
            let mut c = pair_input(Vec3::new(w, 0.0, 0.0), Vec3::zeros(), 1e-5);
            c.bodies.radius_i = 0.008;
            let t = once::<TypeD>(&P, &c);
            assert!((t.on_i.x + 0.1 * 0.008).abs() < 1e-15, "|ω| = {w}");
            assert_eq!(t.on_j, Vec3::zeros(), "j does not roll and gets no reaction");
        }
    }

    #[test]
    fn rigid_co_rotation_is_resisted() {
        let w = Vec3::new(0.0, 4.0, 0.0);
        let t = once::<TypeD>(&P, &pair_input(w, w, 1e-5));
        assert!((t.on_i.y + 0.1 * 0.005).abs() < 1e-15 && (t.on_j.y + 0.1 * 0.005).abs() < 1e-15);
    }
}
