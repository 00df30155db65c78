//! Model E — rolling-velocity spring with a Coulomb-type cap (Iwashita & Oda 1998 in force
//! form; Luding 2008).
//!
//! v_roll = R_r ω_r × n; ξ_r += v_roll Δt; F_r = −k_roll ξ_r capped at μ_r F_N (ξ_r rescaled);
//! M = R_r n × F_r on i, −M on j.
//!
//! Parameters: μ_r (dimensionless, required), k_roll (N/m, default the contact's tangential
//! stiffness S_t). History: ξ_r (m, tangent plane). Source: SPEC §5.

use super::slider::{self, SliderHistory, SliderParams};
use super::{RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque};
use crate::real::{Coef, Real};

/// Marker of model E.
#[derive(Debug, Clone, Copy)]
pub struct TypeE;

impl RollingModel for TypeE {
    rolling_boilerplate!(E, SliderParams, Slider(SliderHistory));
    #[inline(always)]
    fn law<T: Real>(p: &Coef<'_, T, SliderParams>, c: &RollingInput<T>, h: &mut T::V) -> RollingTorque<T> {
        slider::update::<T, false>(p, c, h)
    }
    #[inline(always)]
    fn stored_energy(p: &SliderParams, c: &RollingInput, h: &SliderHistory) -> f64 {
        slider::spring_energy(p, c, h)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::MuUnit;
    use super::*;
    use crate::Vec3;

    const P: SliderParams = SliderParams { mu_r: 0.1, k_roll: None, gamma_roll: None, eta_r: 0.3, unit: MuUnit::PerRadius };

    #[test]
    fn common() {
        common_checks::<TypeE>(&P);
    }

    #[test]
    fn spring_then_cap_at_mu_r_fn_times_r() {
        // k_roll = S_t = 8000 N/m; v_roll = R_r ω = 2.5e-3 m/s; cap μ_r F_N = 0.1 N.
        let c = pair_input(Vec3::new(0.0, 1.0, 0.0), Vec3::zeros(), 1e-3);
        let mut h = SliderHistory::default();
        let t1 = TypeE::torque(&P, &c, &mut h);
        assert!((t1.on_i.y + 0.0025 * 8000.0 * 2.5e-3 * 1e-3).abs() < 1e-15, "{:?}", t1.on_i);
        for _ in 0..100 {
            TypeE::torque(&P, &c, &mut h);
        }
        let t = TypeE::torque(&P, &c, &mut h);
        assert!((t.on_i.y + 0.0025 * 0.1).abs() < 1e-15, "capped: {:?}", t.on_i);
    }

    #[test]
    fn rigid_co_rotation_gives_no_torque() {
        let w = Vec3::new(2.0, 5.0, 0.0);
        assert_eq!(once::<TypeE>(&P, &pair_input(w, w, 1e-5)), RollingTorque::default());
    }
}
