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

use super::{NormalInput, NormalOutput};

/// How the Hooke stiffness is set.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum HookeStiffness {
    /// A given k_n, N/m.
    Given(f64),
    /// Derived from E*, R*, m* and this characteristic impact velocity, m/s.
    FromImpactVelocity(f64),
}

impl HookeStiffness {
    /// k_n for a contact with effective radius, mass and modulus.
    #[inline]
    pub fn k_n(&self, radius: f64, mass: f64, youngs: f64) -> f64 {
        match *self {
            HookeStiffness::Given(k) => k,
            HookeStiffness::FromImpactVelocity(v) => {
                let a = radius.sqrt() * youngs;
                16.0 / 15.0 * a * (15.0 * mass * v * v / (16.0 * a)).powf(0.2)
            }
        }
    }
}

/// Evaluates the linear law for one contact.
#[inline]
pub fn evaluate(k: &HookeStiffness, inp: &NormalInput) -> NormalOutput {
    let k_n = k.k_n(inp.radius, inp.mass, inp.youngs);
    let elastic = k_n * inp.overlap;
    let gamma_n = -2.0 * inp.beta * (k_n * inp.mass).sqrt();
    let k_t = k_n * 4.0 * inp.shear / inp.youngs;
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
