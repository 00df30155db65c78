//! Time-step guidance (SPEC §7).
//!
//! Criteria, each for the smallest particle of each material in use:
//! - Rayleigh time T_R = π R √(ρ/G) / (0.1631 ν + 0.8766) (the time a Rayleigh wave needs to
//!   cross a particle);
//! - Hertz contact time T_H = 2.87 (m*² / (R* E*² v))^{1/5} for an impact at `v_impact`, for
//!   every pair of materials that interact (and particle–wall); for Hooke pairs the linear
//!   contact time π √(m*/k_n) / √(1 − ζ²) instead.
//!
//! - rolling spring period T_roll = 2π √(I / k_r) where model C or C-modified is used, with k_r
//!   evaluated at the peak of the same impact (the stiffest the spring gets; for C, I = I_r and
//!   R_r = R*; for C-modified, I = (2/5) m R² and R_p = R).
//!
//! Recommended Δt = min(0.2 T_R, T_H / 30, T_roll / 30): the usual 20 % of Rayleigh, and at least 30 steps
//! per contact so restitution and peak force stay within about 1 % (the foundation tests measure
//! this). A Δt above the recommendation is reported as a warning by the callers.

use crate::contact::normal::{damping_beta, NormalModel};
use crate::contact::rolling::{EpsdParams, RollingSpec};
use crate::error::{positive, DemError, Result};
use crate::material::{EffectiveModuli, MaterialId};
use crate::world::Simulation;

/// Fraction of the Rayleigh time recommended as the largest step.
pub const RAYLEIGH_FRACTION: f64 = 0.2;
/// Minimum number of steps per contact recommended.
pub const STEPS_PER_CONTACT: f64 = 30.0;

/// The criteria and the recommended step, all in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct DtSuggestion {
    /// Rayleigh time of the smallest particle, s.
    pub rayleigh_time: f64,
    /// Shortest contact duration at the given impact velocity, s.
    pub hertz_time: f64,
    /// Shortest rolling-spring period (models C, C-modified), s; `None` if no such model.
    pub rolling_time: Option<f64>,
    /// Impact velocity used, m/s.
    pub impact_velocity: f64,
    /// Recommended largest step, s.
    pub recommended: f64,
    /// Which criterion limits (`rayleigh`, `hertz` or `rolling`).
    pub limited_by: &'static str,
}

/// Steps per period below which explicit integration of a spring is unstable (ω Δt > 2).
pub const STABILITY_STEPS: f64 = std::f64::consts::PI;

impl DtSuggestion {
    /// A plain-words warning if `dt` exceeds the recommendation: which criteria it breaks, what
    /// that does to the results, whether the run will blow up, and the step to use instead.
    pub fn warning(&self, dt: f64) -> Option<String> {
        if dt <= self.recommended {
            return None;
        }
        let mut why = Vec::new();
        let mut unstable = false;
        if dt > RAYLEIGH_FRACTION * self.rayleigh_time {
            why.push(format!(
                "it is {} % of the Rayleigh time of the smallest particle ({:.3e} s; at most {:.0} % is safe)",
                rounded(100.0 * dt / self.rayleigh_time, 0),
                self.rayleigh_time,
                100.0 * RAYLEIGH_FRACTION
            ));
        }
        let steps = self.hertz_time / dt;
        if steps < STEPS_PER_CONTACT {
            unstable |= steps < STABILITY_STEPS;
            why.push(format!(
                "a collision of the smallest particles at {:.3} m/s lasts {:.3e} s, which this step resolves in only {} steps \
                 (at least {STEPS_PER_CONTACT:.0} are needed for the restitution and peak force to be right)",
                self.impact_velocity,
                self.hertz_time,
                rounded(steps, 1)
            ));
        }
        if let Some(t) = self.rolling_time {
            let steps = t / dt;
            if steps < STEPS_PER_CONTACT {
                unstable |= steps < STABILITY_STEPS;
                why.push(format!(
                    "the rolling spring (model C or C-modified) oscillates with a period of {t:.3e} s, only {} steps: \
                     the rolling torque will {}",
                    rounded(steps, 1),
                    if steps < STABILITY_STEPS { "grow without bound" } else { "ring and over- or undershoot" }
                ));
            }
        }
        let verdict = if unstable {
            "This step is beyond the stability limit of the integrator: the run will blow up."
        } else {
            "The run may stay stable, but its results will be inaccurate."
        };
        Some(format!("dt = {dt:.3e} s is too large: {}. {verdict} Use dt <= {:.3e} s ({}-limited).", why.join("; "), self.recommended, self.limited_by))
    }
}

/// `x` with `decimals` decimals below 10⁴, in scientific notation above (a percentage of 10⁹⁸ %
/// is written 1.00e98, not as 99 digits).
fn rounded(x: f64, decimals: usize) -> String {
    if x.abs() >= 1e4 {
        format!("{x:.2e}")
    } else {
        format!("{x:.decimals$}")
    }
}

/// Computes the criteria for the particles and interactions of `sim`.
pub fn suggest_dt(sim: &Simulation, v_impact: f64) -> Result<DtSuggestion> {
    positive("v_impact", v_impact)?;
    let parts = sim.particles();
    if parts.is_empty() {
        return Err(DemError::param("n_particles", 0, "suggest_dt needs at least one particle"));
    }
    // Smallest particle of each material in use: (material, radius, mass).
    let mut smallest: Vec<(MaterialId, f64, f64)> = Vec::new();
    for k in 0..parts.len() {
        let m = parts.material[k];
        match smallest.iter_mut().find(|s| s.0 == m) {
            Some(s) if parts.radius[k] < s.1 => *s = (m, parts.radius[k], parts.mass[k]),
            Some(_) => {}
            None => smallest.push((m, parts.radius[k], parts.mass[k])),
        }
    }
    let mats = sim.materials();
    let mut t_r = f64::INFINITY;
    for &(m, r, _) in &smallest {
        let mat = mats.get(m, "material")?;
        let t = std::f64::consts::PI * r * (mat.density / mat.shear_modulus()).sqrt() / (0.1631 * mat.poisson_ratio + 0.8766);
        t_r = t_r.min(t);
    }
    // (contact time, rolling period) of a contact of the smallest particles of two materials;
    // for particle pairs `other` is the partner's (radius, mass), for walls None.
    let contact_time = |ma: MaterialId, mb: MaterialId, own: (f64, f64), other: Option<(f64, f64)>| -> Option<(f64, Option<f64>)> {
        let p = sim.interactions().get(ma, mb)?;
        let e = EffectiveModuli::of(mats.get(ma, "material").ok()?, mats.get(mb, "material").ok()?).ok()?;
        let (rstar, mstar) = match other {
            Some((rb, mb)) => (own.0 * rb / (own.0 + rb), own.1 * mb / (own.1 + mb)),
            None => own,
        };
        let (t, delta, k_n) = match p.normal {
            NormalModel::Hertz => {
                let delta = (15.0 * mstar * v_impact * v_impact / (16.0 * e.youngs * rstar.sqrt())).powf(0.4);
                let t = 2.87 * (mstar * mstar / (rstar * e.youngs * e.youngs * v_impact)).powf(0.2);
                (t, delta, 4.0 / 3.0 * e.youngs * (rstar * delta).sqrt())
            }
            NormalModel::Hooke(k) => {
                let kn = k.k_n(rstar, mstar, e.youngs);
                let zeta = -damping_beta(p.restitution);
                (std::f64::consts::PI * (mstar / kn).sqrt() / (1.0 - zeta * zeta).sqrt(), v_impact * (mstar / kn).sqrt(), kn)
            }
        };
        let load = k_n * delta;
        let s_t = 8.0 * e.shear * (rstar * delta).sqrt();
        let period = |q: &EpsdParams, r: f64, inertia: f64| {
            let k_r = q.stiffness.k_r(q, r, load, k_n, s_t);
            (k_r > 0.0).then(|| 2.0 * std::f64::consts::PI * (inertia / k_r).sqrt())
        };
        let (ri, mi) = own;
        let roll = match &p.rolling {
            RollingSpec::C(q) => {
                let inv = 1.0 / (1.4 * mi * ri * ri) + other.map_or(0.0, |(rb, mb)| 1.0 / (1.4 * mb * rb * rb));
                period(q, rstar, 1.0 / inv)
            }
            RollingSpec::CModified(q) => period(q, ri, 0.4 * mi * ri * ri),
            _ => None,
        };
        Some((t, roll))
    };
    let mut t_h = f64::INFINITY;
    let mut t_roll: Option<f64> = None;
    let mut note = |found: Option<(f64, Option<f64>)>| {
        if let Some((t, roll)) = found {
            t_h = t_h.min(t);
            if let Some(r) = roll {
                t_roll = Some(t_roll.map_or(r, |x: f64| x.min(r)));
            }
        }
    };
    for (a, &(ma, ra, ma_mass)) in smallest.iter().enumerate() {
        for &(mb, rb, mb_mass) in &smallest[a..] {
            note(contact_time(ma, mb, (ra, ma_mass), Some((rb, mb_mass))));
        }
        for w in sim.walls() {
            note(contact_time(ma, w.material, (ra, ma_mass), None));
        }
    }
    let by_r = RAYLEIGH_FRACTION * t_r;
    let by_h = t_h / STEPS_PER_CONTACT;
    let by_roll = t_roll.map_or(f64::INFINITY, |t| t / STEPS_PER_CONTACT);
    let (recommended, limited_by) =
        [(by_r, "rayleigh"), (by_h, "hertz"), (by_roll, "rolling")].into_iter().fold(
            (f64::INFINITY, "rayleigh"),
            |best, c| {
                if c.0 < best.0 {
                    c
                } else {
                    best
                }
            },
        );
    Ok(DtSuggestion { rayleigh_time: t_r, hertz_time: t_h, rolling_time: t_roll, impact_velocity: v_impact, recommended, limited_by })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn suggestion(rolling_time: Option<f64>) -> DtSuggestion {
        let (t_r, t_h) = (1e-3, 3e-3);
        let by_roll = rolling_time.map_or(f64::INFINITY, |t| t / STEPS_PER_CONTACT);
        let (recommended, limited_by) = if by_roll < t_h / STEPS_PER_CONTACT { (by_roll, "rolling") } else { (t_h / STEPS_PER_CONTACT, "hertz") };
        DtSuggestion { rayleigh_time: t_r, hertz_time: t_h, rolling_time, impact_velocity: 1.0, recommended, limited_by }
    }

    #[test]
    fn no_warning_at_the_recommended_step() {
        let s = suggestion(None);
        assert_eq!(s.warning(s.recommended), None);
    }

    #[test]
    fn an_unresolved_rolling_spring_is_named() {
        // Contact resolved (30 steps), rolling spring period only 10 steps: inaccurate, stable.
        let s = suggestion(Some(1e-3));
        let w = s.warning(1e-4).expect("dt above the rolling limit");
        assert!(w.contains("rolling spring") && w.contains("10.0 steps") && w.contains("ring"), "{w}");
        assert!(w.contains("may stay stable") && w.contains(&format!("{:.3e}", s.recommended)), "{w}");
        // Period of 2 steps: beyond the stability limit of explicit integration.
        let w = s.warning(5e-4).unwrap();
        assert!(w.contains("grow without bound") && w.contains("will blow up"), "{w}");
    }

    #[test]
    fn a_short_contact_is_named_with_its_step_count() {
        let s = suggestion(None);
        let w = s.warning(3e-4).unwrap();
        assert!(w.contains("only 10.0 steps") && w.contains("30 % of the Rayleigh time"), "{w}");
        assert!(s.warning(1.5e-3).unwrap().contains("will blow up"));
    }
}
