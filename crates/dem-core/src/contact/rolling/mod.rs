//! Rolling resistance slot (SPEC §5).
//!
//! The slot exists so that an interaction names its rolling model once; the seven models of the
//! seed paper are added behind this enum by the rolling-resistance work. Today only `none`.

/// The rolling-resistance model of a material pair.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RollingSpec {
    /// No rolling resistance: no torque, no history, no work in the force loop.
    #[default]
    None,
}

impl RollingSpec {
    /// The keys users can type, in the order they are documented.
    pub const KEYS: &'static [&'static str] = &["none"];

    /// Looks a model up by its key.
    pub fn from_key(key: &str) -> crate::Result<Self> {
        match key {
            "none" => Ok(RollingSpec::None),
            _ => Err(crate::DemError::param("rolling", key, format!("unknown rolling model; valid: {}", Self::KEYS.join(", ")))),
        }
    }
}
