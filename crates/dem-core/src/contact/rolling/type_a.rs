//! Model A — constant directional torque (Zhou et al. 1999; LIGGGHTS `cdt`).
//!
//! M = −μ_r R_r F_N ω_r/‖ω_r‖ on i, −M on j; zero when ω_r = 0.
//!
//! Parameters: μ_r (dimensionless, required). History: none. The torque depends on the
//! direction of ω_r only, never on its magnitude (a viscous variant is a different model, B).
//! Source: SPEC §5; Ai et al. (2011) model type A.

use super::epsd::arm;
use super::{FrictionParams, RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque};
use crate::real::{unit_or_zero, Coef, Real, Vector};

/// Marker of model A.
#[derive(Debug, Clone, Copy)]
pub struct TypeA;

impl RollingModel for TypeA {
    rolling_boilerplate!(A, FrictionParams, none);
    #[inline(always)]
    fn law<T: Real>(p: &Coef<'_, T, FrictionParams>, c: &RollingInput<T>, _: &mut ()) -> RollingTorque<T> {
        let dir = unit_or_zero::<T>(&c.relative_rolling());
        RollingTorque::pair((-dir).scale(p.num(|q| q.mu_r) * arm(p, c.radius) * c.normal_load))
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
        common_checks::<TypeA>(&P);
    }

    #[test]
    fn magnitude_is_mu_r_r_fn_whatever_the_speed() {
        for w in [1e-6, 1.0, 1e4] {
            let t = once::<TypeA>(&P, &pair_input(Vec3::new(w, 0.0, 0.0), Vec3::zeros(), 1e-5));
            // R_r = R* = 2.5 mm, F_N = 1 N.
            assert!((t.on_i.x + 0.1 * 0.0025).abs() < 1e-15, "|ω| = {w}: {:?}", t.on_i);
            assert_eq!(t.on_j, -t.on_i);
        }
    }

    #[test]
    fn rigid_co_rotation_gives_no_torque() {
        let w = Vec3::new(2.0, 5.0, 0.0);
        assert_eq!(once::<TypeA>(&P, &pair_input(w, w, 1e-5)), RollingTorque::default());
    }
}
