//! Interaction table: contact coefficients per pair of materials.

use crate::contact::normal::{damping_beta, hooke::HookeStiffness};
use crate::contact::{Cohesion, NormalModel, PairParams, RollingSpec};
use crate::error::{non_negative, DemError, Result};
use crate::material::{EffectiveModuli, MaterialId, MaterialSet};
use std::collections::BTreeMap;

/// Coefficients of the contact between two materials, as the user gives them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InteractionParams {
    /// Normal restitution e ∈ (0, 1].
    pub restitution: f64,
    /// Sliding (Coulomb) friction μ_s ≥ 0.
    pub sliding_friction: f64,
    /// Normal law.
    pub normal: NormalModel,
    /// Clip the total normal force at zero (no attraction at the end of an impact).
    pub no_tension: bool,
    /// Rolling resistance model.
    pub rolling: RollingSpec,
    /// Adhesion (see [`crate::contact::cohesion`]); set with [`InteractionParams::with_cohesion`].
    pub cohesion: Cohesion,
}

impl InteractionParams {
    /// Builds and checks a set of coefficients.
    pub fn new(restitution: f64, sliding_friction: f64, normal: NormalModel, no_tension: bool, rolling: RollingSpec) -> Result<Self> {
        if !(restitution > 0.0 && restitution <= 1.0) {
            return Err(DemError::param("restitution", restitution, "must lie in (0, 1]"));
        }
        non_negative("sliding_friction", sliding_friction)?;
        if let NormalModel::Hooke(k) = normal {
            match k {
                HookeStiffness::Given(k) if !(k.is_finite() && k > 0.0) => return Err(DemError::param("k_n", k, "must be finite and > 0")),
                HookeStiffness::FromImpactVelocity(v) if !(v.is_finite() && v > 0.0) => {
                    return Err(DemError::param("characteristic_velocity", v, "must be finite and > 0"))
                }
                _ => {}
            }
        }
        Ok(InteractionParams { restitution, sliding_friction, normal, no_tension, rolling, cohesion: Cohesion::None })
    }

    /// These coefficients with adhesion `cohesion`, checked: JKR replaces the Hertz law, so it
    /// is refused with the linear one.
    pub fn with_cohesion(self, cohesion: Cohesion) -> Result<Self> {
        cohesion.check()?;
        if cohesion.is_jkr() && !matches!(self.normal, NormalModel::Hertz) {
            return Err(DemError::param("cohesion", "jkr", "JKR replaces the Hertz law: it needs normal='hertz'"));
        }
        Ok(InteractionParams { cohesion, ..self })
    }
}

/// Interactions keyed by unordered material pair.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct InteractionTable {
    table: BTreeMap<(MaterialId, MaterialId), InteractionParams>,
}

fn key(a: MaterialId, b: MaterialId) -> (MaterialId, MaterialId) {
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}

impl InteractionTable {
    /// Sets (or replaces) the interaction of materials `a` and `b`.
    pub fn set(&mut self, a: MaterialId, b: MaterialId, p: InteractionParams) {
        self.table.insert(key(a, b), p);
    }

    /// Every interaction set, keyed by (lower, higher) material id.
    pub fn iter(&self) -> impl Iterator<Item = (&(MaterialId, MaterialId), &InteractionParams)> {
        self.table.iter()
    }

    /// The interaction of materials `a` and `b`, if set.
    pub fn get(&self, a: MaterialId, b: MaterialId) -> Option<&InteractionParams> {
        self.table.get(&key(a, b))
    }

    /// Compiles a dense `n × n` matrix of [`PairParams`] for the materials in `materials`.
    /// Pairs that are not set stay `None`; pairs of two rigid materials too.
    pub fn compile(&self, materials: &MaterialSet) -> CompiledInteractions {
        let n = materials.len();
        let mut pairs = vec![None; n * n];
        let (mut sticky, mut cohesive) = (false, false);
        for (&(a, b), p) in &self.table {
            let (Ok(ma), Ok(mb)) = (materials.get(a, "material"), materials.get(b, "material")) else {
                continue;
            };
            let Ok(moduli) = EffectiveModuli::of(ma, mb) else {
                continue;
            };
            let pp = PairParams {
                moduli,
                beta: damping_beta(p.restitution),
                friction: p.sliding_friction,
                normal: p.normal,
                no_tension: p.no_tension,
                rolling: p.rolling,
                cohesion: p.cohesion,
            };
            sticky |= p.cohesion.is_jkr();
            cohesive |= !matches!(p.cohesion, Cohesion::None);
            pairs[a.0 as usize * n + b.0 as usize] = Some(pp);
            pairs[b.0 as usize * n + a.0 as usize] = Some(pp);
        }
        CompiledInteractions { n, pairs, sticky, cohesive }
    }
}

/// Dense lookup of compiled pair coefficients.
#[derive(Debug, Clone, Default)]
pub struct CompiledInteractions {
    n: usize,
    pairs: Vec<Option<PairParams>>,
    /// Whether a pair's contacts outlive the overlap (JKR).
    sticky: bool,
    /// Whether some pair adheres (any cohesion model).
    cohesive: bool,
}

impl CompiledInteractions {
    /// Coefficients of the pair, if set.
    #[inline(always)]
    pub fn get(&self, a: MaterialId, b: MaterialId) -> Option<&PairParams> {
        self.pairs.get(a.0 as usize * self.n + b.0 as usize).and_then(|p| p.as_ref())
    }

    /// Whether some pair's contacts hold beyond touching (JKR): the contact tests then keep an
    /// accepted contact out to its reach ([`Cohesion::reach`]).
    #[inline(always)]
    pub fn sticky(&self) -> bool {
        self.sticky
    }

    /// Whether some pair adheres (any cohesion model): the loops without it are compiled
    /// without the adhesive law.
    #[inline(always)]
    pub fn cohesive(&self) -> bool {
        self.cohesive
    }
}
