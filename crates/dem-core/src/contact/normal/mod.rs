//! Normal contact force models (SPEC §3).
//!
//! Each model turns the overlap δ and the normal approach velocity into the scalar normal force
//! along the unit normal n (positive = repulsive on particle i). The restitution coefficient e
//! enters through β = ln e / √(ln² e + π²) (β ≤ 0; β = 0 for e = 1).

pub mod hertz;
pub mod hooke;

/// Which normal force law a material pair uses.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum NormalModel {
    /// Hertz with Tsuji-type damping (the default), see [`hertz`].
    Hertz,
    /// Linear spring-dashpot, see [`hooke`].
    Hooke(hooke::HookeStiffness),
}

/// What a normal model returns for one contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalOutput {
    /// Total normal force along n (elastic + damping), N; negative = attractive.
    pub force: f64,
    /// Elastic part only, N.
    pub elastic: f64,
    /// Tangential stiffness S_t to pair with this normal law, N/m.
    pub tangential_stiffness: f64,
    /// Tangential damping coefficient γ_t (≥ 0), N·s/m.
    pub tangential_damping: f64,
}

/// Damping ratio β = ln e / √(ln² e + π²) of a restitution coefficient e ∈ (0, 1].
pub fn damping_beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// Inputs shared by the normal models for one contact.
#[derive(Debug, Clone, Copy)]
pub struct NormalInput {
    /// Overlap δ > 0, m.
    pub overlap: f64,
    /// Normal component of the relative velocity, v·n (negative while approaching), m/s.
    pub normal_velocity: f64,
    /// Effective radius R*, m.
    pub radius: f64,
    /// Effective mass m*, kg.
    pub mass: f64,
    /// Effective Young's modulus E*, Pa.
    pub youngs: f64,
    /// Effective shear modulus G*, Pa.
    pub shear: f64,
    /// √(4G*/E*), see [`crate::material::EffectiveModuli::damping_ratio_t`].
    pub damping_ratio_t: f64,
    /// Damping ratio β of the pair's restitution (≤ 0).
    pub beta: f64,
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

    /// Evaluates the model. `no_tension` clips the total force at zero.
    #[inline(always)]
    pub fn evaluate(&self, inp: &NormalInput, no_tension: bool) -> NormalOutput {
        let mut out = match self {
            NormalModel::Hertz => hertz::evaluate(inp),
            NormalModel::Hooke(k) => hooke::evaluate(k, inp),
        };
        if no_tension && out.force < 0.0 {
            out.force = 0.0;
        }
        out
    }
}
