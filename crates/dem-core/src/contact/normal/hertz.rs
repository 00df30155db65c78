//! Hertz normal force with velocity-proportional damping (the Hertz–Mindlin model of
//! LIGGGHTS `model hertz`, EDEM and Tsuji et al. 1992).
//!
//! F_el = (4/3) E* √R* δ^{3/2};  S_n = 2 E* √(R* δ);  γ_n = −2 √(5/6) β √(S_n m*);
//! F_n = F_el − γ_n v_n   (scalar along n, v_n = v·n).
//!
//! Tangential partner (Mindlin): S_t = 8 G* √(R* δ), γ_t = −2 √(5/6) β √(S_t m*).
//!
//! Parameters: E*, G* in Pa, R* in m, m* in kg, β dimensionless (from restitution e).
//! No history. Source: SPEC §3–4; Di Renzo & Di Maio (2004); LIGGGHTS documentation.

use super::{NormalInput, NormalOutput};
use crate::real::Real;

/// √(5/6), of the damping coefficient.
pub const SQRT_5_6: f64 = 0.912_870_929_175_276_9;

/// Evaluates the Hertz law for a contact (or one per lane).
#[inline(always)]
pub fn evaluate<T: Real>(inp: &NormalInput<T>) -> NormalOutput<T> {
    let sqrt_rd = (inp.radius * inp.overlap).sqrt();
    let s_n = T::splat(2.0) * inp.youngs * sqrt_rd;
    let elastic = T::splat(2.0 / 3.0) * s_n * inp.overlap; // = 4/3 E* √R* δ^{3/2}
    let gamma_n = T::splat(-2.0 * SQRT_5_6) * inp.beta * (s_n * inp.mass).sqrt();
    let s_t = T::splat(8.0) * inp.shear * sqrt_rd;
    // = −2 √(5/6) β √(S_t m*), as S_t/S_n = 4G*/E*.
    let gamma_t = gamma_n * inp.damping_ratio_t;
    NormalOutput { force: elastic - gamma_n * inp.normal_velocity, elastic, tangential_stiffness: s_t, tangential_damping: gamma_t }
}

/// The Hertz law's stiffnesses and forces at contact radius `a` in place of √(R* δ): the
/// repulsive part of the JKR law ([`crate::contact::cohesion`]), F = 4 E* a³/(3R*) − γ_n v_n.
#[inline(always)]
pub fn evaluate_at_radius<T: Real>(inp: &NormalInput<T>, a: T) -> NormalOutput<T> {
    let s_n = T::splat(2.0) * inp.youngs * a;
    let elastic = T::splat(2.0 / 3.0) * s_n * a * a / inp.radius;
    let gamma_n = T::splat(-2.0 * SQRT_5_6) * inp.beta * (s_n * inp.mass).sqrt();
    let s_t = T::splat(8.0) * inp.shear * a;
    let gamma_t = gamma_n * inp.damping_ratio_t;
    NormalOutput { force: elastic - gamma_n * inp.normal_velocity, elastic, tangential_stiffness: s_t, tangential_damping: gamma_t }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::normal::damping_beta;

    fn input(overlap: f64, vn: f64, e: f64) -> NormalInput {
        NormalInput {
            overlap,
            normal_velocity: vn,
            radius: 0.01,
            mass: 0.02,
            youngs: 1e8,
            shear: 4e7,
            damping_ratio_t: (4.0f64 * 4e7 / 1e8).sqrt(),
            beta: damping_beta(e),
        }
    }

    #[test]
    fn elastic_force_is_hertz() {
        let out = evaluate(&input(1e-5, 0.0, 1.0));
        let exact = 4.0 / 3.0 * 1e8 * 0.01f64.sqrt() * 1e-5f64.powf(1.5);
        assert!((out.elastic - exact).abs() < 1e-12 * exact);
        assert_eq!(out.force, out.elastic);
    }

    #[test]
    fn damping_opposes_approach_and_vanishes_for_e_one() {
        let approach = evaluate(&input(1e-5, -1.0, 0.5));
        assert!(approach.force > approach.elastic);
        let sep = evaluate(&input(1e-5, 1.0, 0.5));
        assert!(sep.force < sep.elastic);
        let el = evaluate(&input(1e-5, -1.0, 1.0));
        assert_eq!(el.force, el.elastic);
    }
}
