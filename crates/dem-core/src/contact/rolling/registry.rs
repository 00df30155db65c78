//! The one table of rolling models: keys, parameters with units and defaults, and the builder
//! that turns a key and named parameters into a [`RollingSpec`], refusing anything else with
//! the valid choices in the message.

use super::{EpsdParams, FrictionParams, MuUnit, RollingSpec, RollingStiffness, SliderParams};
use crate::error::{DemError, Result};

/// One parameter of a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamInfo {
    /// Name users type.
    pub name: &'static str,
    /// SI unit (`1` for dimensionless, `text` for a choice).
    pub unit: &'static str,
    /// Default, as text (`required` if none).
    pub default: &'static str,
    /// What it is.
    pub doc: &'static str,
}

/// One model of the registry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// Key users type.
    pub key: &'static str,
    /// Group name in the seed paper's classification.
    pub group: &'static str,
    /// Parameters it takes.
    pub params: &'static [ParamInfo],
}

/// A parameter value as given by a user.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    /// A number.
    Number(f64),
    /// A choice (the `stiffness` rule).
    Text(String),
}

const MU_R: ParamInfo = ParamInfo { name: "mu_r", unit: "1", default: "required", doc: "rolling friction coefficient" };
const MU_R_B: ParamInfo = ParamInfo { name: "mu_r", unit: "s/m", default: "required", doc: "viscous rolling coefficient" };
const ETA_R: ParamInfo = ParamInfo { name: "eta_r", unit: "1", default: "0.3", doc: "rolling viscous damping ratio" };
const J_N: ParamInfo = ParamInfo { name: "j_n", unit: "1", default: "0.4", doc: "J_n of the seed stiffness k_r = 2 J_n R F_N" };
const STIFFNESS: ParamInfo = ParamInfo { name: "stiffness", unit: "text", default: "seed", doc: "k_r rule: seed | ai2011 | iwashita" };
const K_ROLL: ParamInfo = ParamInfo { name: "k_roll", unit: "N/m", default: "S_t", doc: "rolling spring stiffness (default: tangential stiffness)" };
const GAMMA_ROLL: ParamInfo = ParamInfo { name: "gamma_roll", unit: "N*s/m", default: "2 eta_r sqrt(m* k_roll)", doc: "rolling dashpot coefficient" };
const MU_R_UNIT: ParamInfo = ParamInfo {
    name: "mu_r_unit",
    unit: "text",
    default: "1",
    doc: "1: the cap is mu_r R F_N; m: mu_r is the torque arm itself, the cap mu_r F_N (the seed paper's reading)",
};
const MU_R_UNIT_B: ParamInfo =
    ParamInfo { name: "mu_r_unit", unit: "text", default: "s/m", doc: "s/m: M = mu_r R F_N R w; s: mu_r is the product mu_r R, M = mu_r F_N R w" };
const ETA_R_F: ParamInfo = ParamInfo { name: "eta_r", unit: "1", default: "0.3", doc: "damping ratio of the default gamma_roll" };

/// Every model, in documentation order.
pub const REGISTRY: &[ModelInfo] = &[
    ModelInfo { key: "none", group: "no rolling resistance", params: &[] },
    ModelInfo { key: "A", group: "constant directional torque", params: &[MU_R, MU_R_UNIT] },
    ModelInfo { key: "B", group: "viscous", params: &[MU_R_B, MU_R_UNIT_B] },
    ModelInfo { key: "C", group: "elastic-plastic spring-dashpot (EPSD)", params: &[MU_R, ETA_R, J_N, STIFFNESS, MU_R_UNIT] },
    ModelInfo { key: "C-modified", group: "EPSD with each particle's own quantities (seed paper)", params: &[MU_R, ETA_R, J_N, STIFFNESS, MU_R_UNIT] },
    ModelInfo { key: "D", group: "individual angular velocity", params: &[MU_R, MU_R_UNIT] },
    ModelInfo { key: "E", group: "rolling-velocity spring", params: &[MU_R, K_ROLL, MU_R_UNIT] },
    ModelInfo { key: "F", group: "spring-dashpot-slider (LAMMPS rolling sds)", params: &[MU_R, K_ROLL, GAMMA_ROLL, ETA_R_F, MU_R_UNIT] },
];

struct Given<'a> {
    model: &'static ModelInfo,
    params: &'a [(String, ParamValue)],
}

impl Given<'_> {
    fn number(&self, name: &str, default: Option<f64>, strictly_positive: bool) -> Result<Option<f64>> {
        let Some((_, v)) = self.params.iter().find(|(n, _)| n == name) else {
            return match default {
                Some(d) => Ok(Some(d)),
                None if name == "mu_r" => Err(DemError::param("mu_r", "missing", format!("rolling model {} needs mu_r", self.model.key))),
                None => Ok(None),
            };
        };
        match v {
            ParamValue::Number(x) if x.is_finite() && (*x > 0.0 || (!strictly_positive && *x == 0.0)) => Ok(Some(*x)),
            ParamValue::Number(x) => Err(DemError::param(name, x, if strictly_positive { "must be finite and > 0" } else { "must be finite and >= 0" })),
            ParamValue::Text(t) => Err(DemError::param(name, t, "must be a number")),
        }
    }
}

fn names(m: &ModelInfo) -> String {
    if m.params.is_empty() {
        "no parameters".into()
    } else {
        m.params.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
    }
}

/// Builds a [`RollingSpec`] from a key and named parameters.
pub fn build(key: &str, params: &[(String, ParamValue)]) -> Result<RollingSpec> {
    let keys: Vec<&str> = REGISTRY.iter().map(|m| m.key).collect();
    let model =
        REGISTRY.iter().find(|m| m.key == key).ok_or_else(|| DemError::param("rolling", key, format!("unknown rolling model; valid: {}", keys.join(", "))))?;
    for (name, _) in params {
        if !model.params.iter().any(|p| p.name == name) {
            return Err(DemError::param(name, "given", format!("rolling model {key} does not take it; valid: {}", names(model))));
        }
    }
    let g = Given { model, params };
    let mu = || -> Result<f64> { Ok(g.number("mu_r", None, false)?.expect("required")) };
    let valid_units = MuUnit::keys(key);
    let unit = match params.iter().find(|(n, _)| n == "mu_r_unit") {
        None => MuUnit::PerRadius,
        Some((_, ParamValue::Text(t))) if t == valid_units[0] => MuUnit::PerRadius,
        Some((_, ParamValue::Text(t))) if t == valid_units[1] => MuUnit::Length,
        Some((_, v)) => {
            let shown = match v {
                ParamValue::Text(t) => t.clone(),
                ParamValue::Number(x) => x.to_string(),
            };
            return Err(DemError::param("mu_r_unit", shown, format!("rolling model {key} takes '{}' or '{}'", valid_units[0], valid_units[1])));
        }
    };
    let epsd = || -> Result<EpsdParams> {
        let stiffness = match params.iter().find(|(n, _)| n == "stiffness") {
            None => RollingStiffness::Seed,
            Some((_, ParamValue::Text(t))) => match t.as_str() {
                "seed" => RollingStiffness::Seed,
                "ai2011" => RollingStiffness::Ai2011,
                "iwashita" => RollingStiffness::Iwashita,
                other => return Err(DemError::param("stiffness", other, format!("valid: {}", RollingStiffness::KEYS.join(", ")))),
            },
            Some((_, ParamValue::Number(x))) => return Err(DemError::param("stiffness", x, format!("must be one of {}", RollingStiffness::KEYS.join(", ")))),
        };
        if stiffness != RollingStiffness::Seed && params.iter().any(|(n, _)| n == "j_n") {
            return Err(DemError::param("j_n", "given", "j_n applies to stiffness='seed' only"));
        }
        Ok(EpsdParams {
            mu_r: mu()?,
            eta_r: g.number("eta_r", Some(0.3), false)?.expect("default"),
            j_n: g.number("j_n", Some(0.4), true)?.expect("default"),
            stiffness,
            unit,
        })
    };
    let slider = || -> Result<SliderParams> {
        Ok(SliderParams {
            mu_r: mu()?,
            k_roll: g.number("k_roll", None, true)?,
            gamma_roll: g.number("gamma_roll", None, false)?,
            eta_r: g.number("eta_r", Some(0.3), false)?.expect("default"),
            unit,
        })
    };
    Ok(match key {
        "none" => RollingSpec::None,
        "A" => RollingSpec::A(FrictionParams { mu_r: mu()?, unit }),
        "B" => RollingSpec::B(FrictionParams { mu_r: mu()?, unit }),
        "C" => RollingSpec::C(epsd()?),
        "C-modified" => RollingSpec::CModified(epsd()?),
        "D" => RollingSpec::D(FrictionParams { mu_r: mu()?, unit }),
        "E" => RollingSpec::E(slider()?),
        "F" => RollingSpec::F(slider()?),
        _ => unreachable!("key checked against the registry"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn num(n: &str, v: f64) -> (String, ParamValue) {
        (n.to_string(), ParamValue::Number(v))
    }

    #[test]
    fn every_registered_key_builds() {
        for m in REGISTRY {
            let p = if m.key == "none" { vec![] } else { vec![num("mu_r", 0.1)] };
            assert_eq!(build(m.key, &p).unwrap().key(), m.key);
        }
    }

    #[test]
    fn refusals_name_the_parameter_and_the_choices() {
        let err = |k: &str, p: &[(String, ParamValue)]| match build(k, p) {
            Err(DemError::Parameter { name, reason, .. }) => (name, reason),
            other => panic!("{other:?}"),
        };
        let (n, r) = err("Z", &[]);
        assert_eq!(n, "rolling");
        assert!(r.contains("C-modified"));
        assert_eq!(err("A", &[]).0, "mu_r");
        assert_eq!(err("A", &[num("mu_r", -0.1)]).0, "mu_r");
        let (n, r) = err("A", &[num("mu_r", 0.1), num("eta_r", 0.3)]);
        assert_eq!(n, "eta_r");
        assert!(r.contains("valid: mu_r"));
        assert_eq!(err("C", &[num("mu_r", 0.1), ("stiffness".into(), ParamValue::Text("x".into()))]).0, "stiffness");
        assert_eq!(err("C", &[num("mu_r", 0.1), num("j_n", 0.4), ("stiffness".into(), ParamValue::Text("iwashita".into()))]).0, "j_n");
        assert_eq!(err("E", &[num("mu_r", 0.1), num("gamma_roll", 1.0)]).0, "gamma_roll");
        assert_eq!(err("F", &[num("mu_r", 0.1), num("k_roll", 0.0)]).0, "k_roll");
        let text = |n: &str, t: &str| (n.to_string(), ParamValue::Text(t.into()));
        let (n, r) = err("A", &[num("mu_r", 0.1), text("mu_r_unit", "mm")]);
        assert_eq!(n, "mu_r_unit");
        assert!(r.contains("'1' or 'm'"), "{r}");
        assert!(err("B", &[num("mu_r", 0.1), text("mu_r_unit", "m")]).1.contains("'s/m' or 's'"));
        assert_eq!(err("D", &[num("mu_r", 0.1), num("mu_r_unit", 1.0)]).0, "mu_r_unit");
    }

    #[test]
    fn mu_r_unit_is_read_for_every_model() {
        let text = |n: &str, t: &str| (n.to_string(), ParamValue::Text(t.into()));
        for m in REGISTRY.iter().filter(|m| m.key != "none") {
            let [per_radius, length] = MuUnit::keys(m.key);
            let unit = |t: &str| match build(m.key, &[num("mu_r", 0.1), text("mu_r_unit", t)]).unwrap() {
                RollingSpec::A(p) | RollingSpec::B(p) | RollingSpec::D(p) => p.unit,
                RollingSpec::C(p) | RollingSpec::CModified(p) => p.unit,
                RollingSpec::E(p) | RollingSpec::F(p) => p.unit,
                RollingSpec::None => unreachable!(),
            };
            assert_eq!(unit(per_radius), MuUnit::PerRadius, "{}", m.key);
            assert_eq!(unit(length), MuUnit::Length, "{}", m.key);
        }
    }
}
