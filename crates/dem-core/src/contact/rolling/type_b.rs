//! Model B — viscous rolling resistance (Zhou et al. 1999 variant; Ai et al. 2011 type B).
//!
//! M = −μ_r R_r F_N (R_r ω_r) on i, −M on j.
//!
//! Parameters: μ_r in **s/m** (required): the torque grows with the rolling speed R_r ω_r, so
//! μ_r carries the inverse of a velocity. History: none. Source: SPEC §5.

use super::epsd::arm;
use super::{FrictionParams, RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque};
use crate::real::{Coef, Real, Vector};

/// Marker of model B.
#[derive(Debug, Clone, Copy)]
pub struct TypeB;

impl RollingModel for TypeB {
    rolling_boilerplate!(B, FrictionParams, none);
    #[inline(always)]
    fn law<T: Real>(p: &Coef<'_, T, FrictionParams>, c: &RollingInput<T>, _: &mut ()) -> RollingTorque<T> {
        RollingTorque::pair((-c.relative_rolling()).scale(p.num(|q| q.mu_r) * arm(p, c.radius) * c.radius * c.normal_load))
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::MuUnit;
    use super::*;
    use crate::Vec3;

    const P: FrictionParams = FrictionParams { mu_r: 0.1, unit: MuUnit::PerRadius };

    #[test]
    fn common() {
        common_checks::<TypeB>(&P);
    }

    #[test]
    fn proportional_to_rolling_speed() {
        let t1 = once::<TypeB>(&P, &pair_input(Vec3::new(1.0, 0.0, 0.0), Vec3::zeros(), 1e-5));
        let t10 = once::<TypeB>(&P, &pair_input(Vec3::new(10.0, 0.0, 0.0), Vec3::zeros(), 1e-5));
        assert!((t1.on_i.x + 0.1 * 0.0025 * 0.0025).abs() < 1e-18);
        assert!((t10.on_i.x / t1.on_i.x - 10.0).abs() < 1e-12);
    }

    #[test]
    fn rigid_co_rotation_gives_no_torque() {
        let w = Vec3::new(2.0, 5.0, 0.0);
        assert_eq!(once::<TypeB>(&P, &pair_input(w, w, 1e-5)), RollingTorque::default());
    }
}
