//! Linear spring-dashpot normal force (LIGGGHTS `model hooke`, Cundall & Strack 1979).
//!
//! F_el = k_n δ;  γ_n = −2 β √(k_n m*);  F_n = F_el − γ_n v_n.
//! The damping ratio is ζ = −β, so the restitution equals e exactly and the contact lasts
//! t_c = π √(m*/k_n) / √(1 − ζ²).
//!
//! k_n, N/m: either given, or derived per contact from E* and a characteristic impact velocity
//! v_c (m/s) with the rule LIGGGHTS documents for `hooke`:
//! k_n = (16/15) √R* E* (15 m* v_c² / (16 √R* E*))^{1/5}, which makes the linear contact's
//! maximum overlap at v_c equal to Hertz's.
//!
//! Tangential partner: k_t = k_n · 4G*/E* (the Mindlin-to-Hertz stiffness ratio, constant here so
//! the model stays linear) and γ_t = −2 β √(k_t m*). No history. Source: SPEC §3.

use super::{NormalInput, NormalModel, NormalOutput};
use crate::real::{Coef, Mask, Real};

/// How the Hooke stiffness is set.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum HookeStiffness {
    /// A given k_n, N/m.
    Given(f64),
    /// Derived from E*, R*, m* and this characteristic impact velocity, m/s.
    FromImpactVelocity(f64),
}

impl HookeStiffness {
    /// k_n of a contact with R*, m* and E*, N/m.
    #[inline]
    pub fn k_n(&self, radius: f64, mass: f64, youngs: f64) -> f64 {
        k_n(&Coef::of(&NormalModel::Hooke(*self)), radius, mass, youngs)
    }
}

/// k_n of each lane's contact (every lane's law is Hooke), N/m: the given one, or the rule of
/// the characteristic velocity (computed only if some lane uses it).
#[inline(always)]
pub fn k_n<T: Real>(m: &Coef<'_, T, NormalModel>, radius: T, mass: T, youngs: T) -> T {
    let given = m.mask(|q| matches!(q, NormalModel::Hooke(HookeStiffness::Given(_))));
    let k = m.num(|q| match q {
        NormalModel::Hooke(HookeStiffness::Given(k)) => *k,
        _ => 0.0,
    });
    if !given.not().any() {
        return k;
    }
    let v = m.num(|q| match q {
        NormalModel::Hooke(HookeStiffness::FromImpactVelocity(v)) => *v,
        _ => 0.0,
    });
    let a = radius.sqrt() * youngs;
    let derived = T::splat(16.0 / 15.0) * a * (T::splat(15.0) * mass * v * v / (T::splat(16.0) * a)).powf(0.2);
    T::select(given, k, derived)
}

/// Evaluates the linear law for each lane's contact (every lane's law is Hooke).
#[inline(always)]
pub fn evaluate<T: Real>(m: &Coef<'_, T, NormalModel>, inp: &NormalInput<T>) -> NormalOutput<T> {
    let k_n = k_n(m, inp.radius, inp.mass, inp.youngs);
    let elastic = k_n * inp.overlap;
    let gamma_n = T::splat(-2.0) * inp.beta * (k_n * inp.mass).sqrt();
    let k_t = k_n * T::splat(4.0) * inp.shear / inp.youngs;
    let gamma_t = gamma_n * inp.damping_ratio_t; // = −2 β √(k_t m*)
    NormalOutput { force: elastic - gamma_n * inp.normal_velocity, elastic, tangential_stiffness: k_t, tangential_damping: gamma_t }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_stiffness_matches_hertz_peak_overlap() {
        // Linear peak overlap v√(m/k) equals Hertz's (15 m v²/(16 E*√R*))^{2/5} at v = v_c.
        let (r, m, e, v) = (0.005, 0.004, 2e7, 1.5);
        let k = HookeStiffness::FromImpactVelocity(v).k_n(r, m, e);
        let linear = v * (m / k).sqrt();
        let hertz = (15.0 * m * v * v / (16.0 * e * r.sqrt())).powf(0.4);
        assert!((linear / hertz - 1.0).abs() < 1e-12, "{linear} vs {hertz}");
    }
}
