//! Cohesion: adhesive normal forces added to the contact law (SPEC §3, issue 28).
//!
//! Three models, per material pair ([`Cohesion`] in [`crate::InteractionParams`]):
//!
//! - **SJKR** (LIGGGHTS `cohesion sjkr`): F_coh = k A while the spheres overlap, attractive,
//!   k the cohesion energy density in J/m³ and A the area of the circle where the two spheres'
//!   surfaces intersect, A = π (S² − d²)(d² − D²) / (4 d²) with S = R_i + R_j, D = R_i − R_j and
//!   d the distance of the centres (LIGGGHTS' formula; for a wall, the sphere's cut by the plane,
//!   A = π δ (2R − δ)). No hysteresis: the force ends with the overlap.
//! - **SJKR2** (LIGGGHTS `cohesion sjkr2`): the same with A = 2π δ (2R*) (R* = R for a wall).
//! - **JKR** (Johnson, Kendall & Roberts 1971; LAMMPS `granular ... jkr`): the Hertz law is
//!   replaced by the JKR one in the contact radius a,
//!   δ = a²/R* − √(2π W a / E*),  F = 4 E* a³/(3 R*) − √(8π W E* a³),
//!   W the work of adhesion in J/m² (W = 2γ for two like surfaces of surface energy γ). A contact
//!   forms when the spheres touch (δ = 0, where a jumps to (2π W R*²/E*)^{1/3}) and holds while
//!   stretched to δ = −δ_c, δ_c = (3/4) (π² W² R*/E*²)^{1/3}, the unstable point under
//!   displacement control (dδ/da = 0); the largest pull a contact holds (under load control) is
//!   F_c = (3/2) π W R*. The damping is Tsuji's with S_n = 2 E* a, the Mindlin spring
//!   S_t = 8 G* a, and the Coulomb limit μ_s (F_n + 2 F_c) (Thornton 1991; LAMMPS' choice).
//!
//! In every model the no-tension clip (`no_tension`) acts on the repulsive part (Hertz or
//! 4E*a³/3R* with the damping) only; the adhesion is added after it. The SJKR models leave the
//! Coulomb limit and the rolling models the repulsive part as their normal load (LIGGGHTS'
//! `tangential_reduce on`), JKR gives them F_n + 2 F_c.
//!
//! Energy (see [`crate::energy`]): the adhesive part has a potential, −k ∫A dδ for the SJKR
//! models and, for JKR, U(a) = E* [8a⁵/(15R*²) − (4/3) c a^{7/2}/R* + c² a²/2] with
//! c = √(2πW/E*), taken from the rupture point (U = 0 at δ = −δ_c, so nothing jumps there); the
//! jump at the formation of a JKR contact (−U at δ = 0) is the hysteresis loss, booked as
//! dissipated (`EnergyLedger::adhesion`).

use crate::error::{DemError, Result};
use crate::real::{Coef, Real};

/// The cohesion of a material pair.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum Cohesion {
    /// No adhesion (the default).
    #[default]
    None,
    /// LIGGGHTS' `sjkr`: k A with the spheres' intersection area; k in J/m³.
    Sjkr {
        /// Cohesion energy density k, J/m³.
        energy_density: f64,
    },
    /// LIGGGHTS' `sjkr2`: k A with A = 4π R* δ; k in J/m³.
    Sjkr2 {
        /// Cohesion energy density k, J/m³.
        energy_density: f64,
    },
    /// Johnson–Kendall–Roberts, with its hysteresis; W in J/m².
    Jkr {
        /// Work of adhesion W, J/m².
        work: f64,
    },
}

/// The model keys, in documentation order.
pub const KEYS: [&str; 4] = ["none", "sjkr", "sjkr2", "jkr"];

impl Cohesion {
    /// The model of key `key` with parameter `value` (k in J/m³ for `sjkr`/`sjkr2`, W in J/m²
    /// for `jkr`, ignored for `none`), checked.
    pub fn from_key(key: &str, value: Option<f64>) -> Result<Self> {
        let c = match (key, value) {
            ("none", _) => Cohesion::None,
            ("sjkr", Some(k)) => Cohesion::Sjkr { energy_density: k },
            ("sjkr2", Some(k)) => Cohesion::Sjkr2 { energy_density: k },
            ("jkr", Some(w)) => Cohesion::Jkr { work: w },
            ("sjkr" | "sjkr2" | "jkr", None) => {
                return Err(DemError::param("cohesion", key, "needs its parameter: energy_density (J/m³) for sjkr/sjkr2, work (J/m²) for jkr"))
            }
            (other, _) => return Err(DemError::param("cohesion", other, "unknown cohesion model; valid: none, sjkr, sjkr2, jkr")),
        };
        c.check()?;
        Ok(c)
    }

    /// Refuses a parameter that is not finite and ≥ 0.
    pub fn check(&self) -> Result<()> {
        match *self {
            Cohesion::None => Ok(()),
            Cohesion::Sjkr { energy_density: k } | Cohesion::Sjkr2 { energy_density: k } if !(k.is_finite() && k >= 0.0) => {
                Err(DemError::param("energy_density", k, "the cohesion energy density must be finite and >= 0 (J/m³)"))
            }
            Cohesion::Jkr { work } if !(work.is_finite() && work >= 0.0) => {
                Err(DemError::param("work", work, "the work of adhesion must be finite and >= 0 (J/m²)"))
            }
            _ => Ok(()),
        }
    }

    /// The model's key.
    pub fn key(&self) -> &'static str {
        match self {
            Cohesion::None => "none",
            Cohesion::Sjkr { .. } => "sjkr",
            Cohesion::Sjkr2 { .. } => "sjkr2",
            Cohesion::Jkr { .. } => "jkr",
        }
    }

    /// Whether the contact outlives the overlap (JKR).
    #[inline(always)]
    pub fn is_jkr(&self) -> bool {
        matches!(self, Cohesion::Jkr { .. })
    }

    /// k of the SJKR models, J/m³ (0 otherwise).
    #[inline(always)]
    pub fn energy_density(&self) -> f64 {
        match *self {
            Cohesion::Sjkr { energy_density } | Cohesion::Sjkr2 { energy_density } => energy_density,
            _ => 0.0,
        }
    }

    /// How far a contact of effective radius `radius` (m) and modulus `youngs` (E*, Pa) holds
    /// beyond touching: δ_c for JKR, 0 otherwise, m.
    #[inline(always)]
    pub fn reach(&self, radius: f64, youngs: f64) -> f64 {
        match *self {
            Cohesion::Jkr { work } => Jkr::new(work, radius, youngs).separation(),
            _ => 0.0,
        }
    }

    /// Whether a contact of effective radius `radius` and modulus `youngs`, at overlap δ ≤ 0,
    /// still holds (JKR, δ > −δ_c; never for the others).
    #[inline(always)]
    pub fn holds(&self, overlap: f64, radius: f64, youngs: f64) -> bool {
        match *self {
            Cohesion::Jkr { work } => Jkr::new(work, radius, youngs).holds(overlap),
            _ => false,
        }
    }

    /// What a contact of effective radius `radius` and modulus `youngs` loses when it forms:
    /// JKR's hysteresis ([`Jkr::formation_loss`]), 0 for the others, J.
    #[inline]
    pub fn formation_loss(&self, radius: f64, youngs: f64) -> f64 {
        match *self {
            Cohesion::Jkr { work } => Jkr::new(work, radius, youngs).formation_loss(),
            _ => 0.0,
        }
    }
}

/// The JKR law of one contact: W, R*, E* (and c = √(2πW/E*)).
#[derive(Debug, Clone, Copy)]
pub struct Jkr {
    /// W, J/m².
    pub work: f64,
    /// R*, m.
    pub radius: f64,
    /// E*, Pa.
    pub youngs: f64,
    /// c = √(2πW/E*), m^{1/2}.
    c: f64,
}

impl Jkr {
    /// The law of a contact.
    #[inline(always)]
    pub fn new(work: f64, radius: f64, youngs: f64) -> Self {
        Jkr { work, radius, youngs, c: (2.0 * std::f64::consts::PI * work / youngs).sqrt() }
    }

    /// c = √(2πW/E*), m^{1/2}.
    #[inline(always)]
    fn c(&self) -> f64 {
        self.c
    }

    /// The overlap at contact radius `a`: δ = a²/R* − c √a, m.
    #[inline(always)]
    pub fn overlap(&self, a: f64) -> f64 {
        a * a / self.radius - self.c() * a.sqrt()
    }

    /// The force at contact radius `a`, N: (repulsive 4E*a³/3R*, adhesive −2E* c a^{3/2}).
    #[inline(always)]
    pub fn force_parts(&self, a: f64) -> (f64, f64) {
        (4.0 * self.youngs * a * a * a / (3.0 * self.radius), -2.0 * self.youngs * self.c() * a * a.sqrt())
    }

    /// The contact radius where dδ/da = 0, a_t = (c R*/4)^{2/3}: the contact breaks there, m.
    #[inline(always)]
    pub fn rupture_radius(&self) -> f64 {
        let x = 0.25 * self.c * self.radius;
        (x * x).cbrt()
    }

    /// δ_c = (3/4) (π² W² R*/E*²)^{1/3}: the contact holds while δ > −δ_c, m.
    #[inline(always)]
    pub fn separation(&self) -> f64 {
        let (w, e) = (self.work, self.youngs);
        0.75 * (std::f64::consts::PI * std::f64::consts::PI * w * w * self.radius / (e * e)).cbrt()
    }

    /// Whether a contact at overlap δ < 0 still holds: δ³ > −δ_c³ (no root taken; the contact
    /// test's form).
    #[inline(always)]
    pub fn holds(&self, overlap: f64) -> bool {
        let (w, e) = (self.work, self.youngs);
        let s = -overlap;
        s * s * s < 0.421_875 * std::f64::consts::PI * std::f64::consts::PI * w * w * self.radius / (e * e)
    }

    /// F_c = (3/2) π W R*, the largest pull the contact holds under load control, N.
    #[inline(always)]
    pub fn pull_off_force(&self) -> f64 {
        1.5 * std::f64::consts::PI * self.work * self.radius
    }

    /// The contact radius a at overlap δ on the stable branch (a > a_t), m: Newton's method on
    /// the convex δ(a) from a point to the right of the root, so each step stays right of it and
    /// the iteration stops when it no longer moves left. Beyond −δ_c: a_t.
    #[inline]
    pub fn contact_radius(&self, overlap: f64) -> f64 {
        let (r, c) = (self.radius, self.c);
        if c == 0.0 {
            return (r * overlap.max(0.0)).sqrt();
        }
        let at = self.rupture_radius();
        // a_s = √(R δ⁺) + 2 (cR)^{2/3} has δ(a_s) ≥ δ (see docs/cohesion.md).
        let cr = c * r;
        let mut a = (r * overlap.max(0.0)).sqrt() + 2.0 * (cr * cr).cbrt();
        for _ in 0..100 {
            let sa = a.sqrt();
            let f = a * a / r - c * sa - overlap;
            let df = 2.0 * a / r - 0.5 * c / sa;
            let next = a - f / df;
            if next.is_nan() || next >= a {
                break;
            }
            if next <= at {
                return at;
            }
            a = next;
        }
        a
    }

    /// The contact radius at which the contact force is `force` (N, ≥ −F_c) on the branch a
    /// load-controlled contact follows (a past the force's minimum at (3cR*/4)^{2/3}), m: by
    /// bisection, for closed-form checks (e.g. the equilibrium of a sphere resting on a plane).
    pub fn radius_at_force(&self, force: f64) -> f64 {
        let total = |a: f64| {
            let (r, ad) = self.force_parts(a);
            r + ad
        };
        let mut lo = (0.75 * self.c() * self.radius).powf(2.0 / 3.0);
        let mut hi = lo.max(1e-300) * 2.0;
        while total(hi) < force {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if total(mid) < force {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// U(a) = E* [8a⁵/(15R*²) − (4/3) c a^{7/2}/R* + c² a²/2]: ∫F dδ along the stable branch
    /// up to a constant, J.
    #[inline]
    fn energy_at(&self, a: f64) -> f64 {
        let (r, c) = (self.radius, self.c());
        self.youngs * (8.0 * a.powi(5) / (15.0 * r * r) - 4.0 / 3.0 * c * a.powi(3) * a.sqrt() / r + 0.5 * c * c * a * a)
    }

    /// The stored energy at contact radius `a`, from the rupture point (0 at δ = −δ_c), J.
    #[inline]
    pub fn potential(&self, a: f64) -> f64 {
        self.energy_at(a) - self.energy_at(self.rupture_radius())
    }

    /// What a contact loses when it forms (the jump of the force at δ = 0): −U at δ = 0, J (> 0).
    #[inline]
    pub fn formation_loss(&self) -> f64 {
        -self.potential(self.contact_radius(0.0))
    }
}

/// Inputs of the cohesion part of one contact's (or each lane's) law.
#[derive(Debug, Clone, Copy)]
pub struct CohesionInput<T: Real> {
    /// δ, m.
    pub overlap: T,
    /// R_i, R_j, m (R_j unused for a wall).
    pub radii: [T; 2],
    /// R*, m.
    pub radius: T,
    /// Whether j is a wall.
    pub wall: bool,
}

/// The SJKR area A of each lane's contact, m² (`linear`: SJKR2's 4π R* δ).
#[inline(always)]
pub fn sjkr_area<T: Real>(c: &CohesionInput<T>, linear: bool) -> T {
    let pi = T::splat(std::f64::consts::PI);
    let d = c.overlap;
    if linear {
        return T::splat(4.0 * std::f64::consts::PI) * c.radius * d;
    }
    let [ri, rj] = c.radii;
    if c.wall {
        return pi * d * (T::splat(2.0) * ri - d);
    }
    let s = ri + rj;
    let dd = ri - rj;
    let dist = s - d;
    pi * d * (s + dist) * (dist - dd) * (dist + dd) / (T::splat(4.0) * dist * dist)
}

/// The adhesive force of an SJKR model on each lane's contact (≤ 0, along n), N.
#[inline(always)]
pub fn sjkr_force<T: Real>(p: &Coef<'_, T, Cohesion>, c: &CohesionInput<T>) -> T {
    let linear = matches!(p.each[0], Cohesion::Sjkr2 { .. });
    -(p.num(|q| q.energy_density()) * sjkr_area(c, linear))
}

/// The SJKR models' stored energy −k ∫₀^δ A dδ' of one contact (≤ 0), J.
pub fn sjkr_potential(coh: &Cohesion, c: &CohesionInput<f64>) -> f64 {
    let pi = std::f64::consts::PI;
    let (k, d) = (coh.energy_density(), c.overlap);
    let integral = match coh {
        Cohesion::Sjkr2 { .. } => 2.0 * pi * c.radius * d * d,
        _ if c.wall => pi * (c.radii[0] * d * d - d * d * d / 3.0),
        _ => {
            let [ri, rj] = c.radii;
            let (s, dd) = (ri + rj, ri - rj);
            let dist = s - d;
            0.25 * pi * d * (s * s + dd * dd - (s * s + s * dist + dist * dist) / 3.0 - s * dd * dd / dist)
        }
    };
    -k * integral
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> Jkr {
        Jkr::new(0.05, 0.004, 2e7)
    }

    #[test]
    fn contact_radius_solves_the_jkr_overlap() {
        let j = law();
        for &d in &[-0.99 * j.separation(), -0.5 * j.separation(), 0.0, 1e-7, 1e-5, 1e-4] {
            let a = j.contact_radius(d);
            assert!((j.overlap(a) - d).abs() <= 1e-9 * j.separation().max(d.abs()), "δ {d}: a {a} gives {}", j.overlap(a));
            assert!(a >= j.rupture_radius());
        }
    }

    #[test]
    fn closed_forms_of_the_pull_off() {
        let j = law();
        // The least force along the branch is −F_c = −(3/2) π W R* (load control).
        let (mut fmin, mut a) = (f64::INFINITY, j.rupture_radius());
        while a < 10.0 * j.rupture_radius() {
            let (r, ad) = j.force_parts(a);
            fmin = fmin.min(r + ad);
            a *= 1.0 + 1e-5;
        }
        assert!((fmin + j.pull_off_force()).abs() < 1e-6 * j.pull_off_force(), "{fmin} vs {}", -j.pull_off_force());
        // δ at the turning point is −δ_c.
        assert!((j.overlap(j.rupture_radius()) + j.separation()).abs() < 1e-12 * j.separation());
    }

    #[test]
    fn potential_is_the_integral_of_the_force() {
        let j = law();
        // ∫ F dδ from −δ_c to δ by the midpoint rule in a.
        let target = 3e-5;
        let (a0, a1) = (j.rupture_radius(), j.contact_radius(target));
        let n = 200_000;
        let mut w = 0.0;
        for k in 0..n {
            let (x, y) = (a0 + (a1 - a0) * k as f64 / n as f64, a0 + (a1 - a0) * (k + 1) as f64 / n as f64);
            let (r, ad) = j.force_parts(0.5 * (x + y));
            w += (r + ad) * (j.overlap(y) - j.overlap(x));
        }
        assert!((j.potential(a1) - w).abs() < 1e-6 * w.abs(), "{} vs {w}", j.potential(a1));
        assert!(j.formation_loss() > 0.0);
    }

    #[test]
    fn sjkr_potential_integrates_its_area() {
        for (coh, wall) in
            [(Cohesion::Sjkr { energy_density: 1e5 }, false), (Cohesion::Sjkr { energy_density: 1e5 }, true), (Cohesion::Sjkr2 { energy_density: 1e5 }, false)]
        {
            let (ri, rj) = (0.004, if wall { f64::INFINITY } else { 0.0025 });
            let radius = if wall { ri } else { ri * rj / (ri + rj) };
            let at = |d: f64| CohesionInput { overlap: d, radii: [ri, if wall { 0.0 } else { rj }], radius, wall };
            let target = 2e-4;
            let n = 100_000;
            let mut w = 0.0;
            for k in 0..n {
                let d = target * (k as f64 + 0.5) / n as f64;
                w += -coh.energy_density() * sjkr_area(&at(d), matches!(coh, Cohesion::Sjkr2 { .. })) * target / n as f64;
            }
            let u = sjkr_potential(&coh, &at(target));
            assert!((u - w).abs() < 1e-7 * w.abs(), "{coh:?} wall {wall}: {u} vs {w}");
        }
    }
}
