//! Normal contact force models (SPEC §3).
//!
//! Each model turns the overlap δ and the normal approach velocity into the scalar normal force
//! along the unit normal n (positive = repulsive on particle i). The restitution coefficient e
//! enters through β = ln e / √(ln² e + π²) (β ≤ 0; β = 0 for e = 1).

pub mod hertz;
pub mod hooke;

use crate::real::{Coef, Real};

/// Which normal force law a material pair uses.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum NormalModel {
    /// Hertz with Tsuji-type damping (the default), see [`hertz`].
    Hertz,
    /// Linear spring-dashpot, see [`hooke`].
    Hooke(hooke::HookeStiffness),
}

/// What a normal model returns for a contact (or one per lane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalOutput<T: Real = f64> {
    /// Total normal force along n (elastic + damping), N; negative = attractive.
    pub force: T,
    /// Elastic part only, N.
    pub elastic: T,
    /// Tangential stiffness S_t to pair with this normal law, N/m.
    pub tangential_stiffness: T,
    /// Tangential damping coefficient γ_t (≥ 0), N·s/m.
    pub tangential_damping: T,
}

/// Damping ratio β = ln e / √(ln² e + π²) of a restitution coefficient e ∈ (0, 1].
pub fn damping_beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// Inputs shared by the normal models for one contact.
#[derive(Debug, Clone, Copy)]
pub struct NormalInput<T: Real = f64> {
    /// Overlap δ > 0, m.
    pub overlap: T,
    /// Normal component of the relative velocity, v·n (negative while approaching), m/s.
    pub normal_velocity: T,
    /// Effective radius R*, m.
    pub radius: T,
    /// Effective mass m*, kg.
    pub mass: T,
    /// Effective Young's modulus E*, Pa.
    pub youngs: T,
    /// Effective shear modulus G*, Pa.
    pub shear: T,
    /// √(4G*/E*), see [`crate::material::EffectiveModuli::damping_ratio_t`].
    pub damping_ratio_t: T,
    /// Damping ratio β of the pair's restitution (≤ 0).
    pub beta: T,
}

impl NormalModel {
    /// Elastic energy stored at an overlap with elastic force `elastic`, J: (2/5) F_el δ for
    /// Hertz (F_el ∝ δ^{3/2}), (1/2) F_el δ for the linear law.
    #[inline(always)]
    pub fn potential(&self, elastic: f64, overlap: f64) -> f64 {
        match self {
            NormalModel::Hertz => 0.4 * elastic * overlap,
            NormalModel::Hooke(_) => 0.5 * elastic * overlap,
        }
    }

    /// Whether two pairs use the same law (Hooke with any stiffness rule counts as one): the
    /// contacts of a group of lanes must.
    #[inline(always)]
    pub fn same_law(&self, o: &NormalModel) -> bool {
        matches!((self, o), (NormalModel::Hertz, NormalModel::Hertz) | (NormalModel::Hooke(_), NormalModel::Hooke(_)))
    }

    /// Evaluates the model of one contact. `no_tension` clips the total force at zero.
    #[inline(always)]
    pub fn evaluate(&self, inp: &NormalInput, no_tension: bool) -> NormalOutput {
        let mut out = evaluate(&Coef::of(self), inp);
        if no_tension && out.force < 0.0 {
            out.force = 0.0;
        }
        out
    }
}

/// The normal law of each lane's contact (every lane's pair uses the same law:
/// [`NormalModel::same_law`]; the Hooke stiffness rule may differ).
#[inline(always)]
pub fn evaluate<T: Real>(m: &Coef<'_, T, NormalModel>, inp: &NormalInput<T>) -> NormalOutput<T> {
    debug_assert!(m.all(|q| q.same_law(m.each[0])), "lanes of one normal law");
    match m.each[0] {
        NormalModel::Hertz => hertz::evaluate(inp),
        NormalModel::Hooke(_) => hooke::evaluate(m, inp),
    }
}
