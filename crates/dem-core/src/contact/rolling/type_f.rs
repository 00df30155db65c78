//! Model F — rolling spring-dashpot-slider (Luding 2008; LAMMPS `rolling sds`).
//!
//! As model E with a dashpot: F_r = −k_roll ξ_r − γ_roll v_roll, capped at μ_r F_N with
//! ξ_r ← −(F_r + γ_roll v_roll)/k_roll; M = R_r n × F_r on i, −M on j.
//!
//! Parameters: μ_r (dimensionless, required), k_roll (N/m, default S_t), γ_roll (N·s/m, default
//! 2 η_r √(m* k_roll)), η_r (dimensionless, default 0.3, for the default γ_roll).
//! History: ξ_r (m, tangent plane). Source: SPEC §5; LAMMPS `pair granular` documentation.

use super::slider::{self, SliderHistory, SliderParams};
use super::{RollingHistory, RollingInput, RollingModel, RollingSpec, RollingTorque};
use crate::real::{Coef, Real};

/// Marker of model F.
#[derive(Debug, Clone, Copy)]
pub struct TypeF;

impl RollingModel for TypeF {
    rolling_boilerplate!(F, SliderParams, Slider(SliderHistory));
    #[inline(always)]
    fn law<T: Real>(p: &Coef<'_, T, SliderParams>, c: &RollingInput<T>, h: &mut T::V) -> RollingTorque<T> {
        slider::update::<T, true>(p, c, h)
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

    const P: SliderParams = SliderParams { mu_r: 0.1, k_roll: Some(5000.0), gamma_roll: Some(2.0), eta_r: 0.3, unit: MuUnit::PerRadius };

    #[test]
    fn common() {
        common_checks::<TypeF>(&P);
        common_checks::<TypeF>(&SliderParams { gamma_roll: None, ..P });
    }

    #[test]
    fn dashpot_adds_to_the_spring_and_cap_holds() {
        let c = pair_input(Vec3::new(0.0, 1.0, 0.0), Vec3::zeros(), 1e-3);
        let mut h = SliderHistory::default();
        let t = TypeF::torque(&P, &c, &mut h);
        let v = 0.0025;
        let f = 5000.0 * v * 1e-3 + 2.0 * v;
        assert!((t.on_i.y + 0.0025 * f).abs() < 1e-15, "{:?}", t.on_i);
        for _ in 0..1000 {
            TypeF::torque(&P, &c, &mut h);
        }
        let t = TypeF::torque(&P, &c, &mut h);
        assert!((t.on_i.y + 0.0025 * 0.1).abs() < 1e-15);
    }

    #[test]
    fn rigid_co_rotation_gives_no_torque() {
        let w = Vec3::new(2.0, 5.0, 0.0);
        assert_eq!(once::<TypeF>(&P, &pair_input(w, w, 1e-5)), RollingTorque::default());
    }
}
