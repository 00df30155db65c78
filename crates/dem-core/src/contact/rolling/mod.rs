//! Rolling resistance (SPEC §5): the seven models of the seed paper behind one trait.
//!
//! Common definitions. ω_rel = ω_i − ω_j (at a wall ω_j is the wall's angular velocity); the
//! rolling part ω_r = ω_rel − (ω_rel·n) n, so twist about n is never resisted here. R_r = R*
//! for a pair and R_i at a wall. The torque M acts on i and −M on j, except for the "own"
//! models (`C-modified`, `D`) which give each particle its own torque and no reaction. Spring
//! histories are projected into the current tangent plane each step, keeping their length.
//!
//! | key | group | file |
//! |---|---|---|
//! | `none` | no resistance | (here) |
//! | `A` | constant directional torque | [`type_a`] |
//! | `B` | viscous | [`type_b`] |
//! | `C` | elastic-plastic spring-dashpot (EPSD) | [`type_c`] |
//! | `C-modified` | EPSD with each particle's own quantities (the seed paper's) | [`type_c_modified`] |
//! | `D` | individual angular velocity | [`type_d`] |
//! | `E` | rolling-velocity spring | [`type_e`] |
//! | `F` | spring-dashpot-slider (LAMMPS `rolling sds`) | [`type_f`] |
//!
//! Cross-code note: LIGGGHTS, LAMMPS and EDEM Type C cap the torque with R* = R/2 for two equal
//! spheres, while `D`, `C-modified` and EDEM's "standard" model use the particle's own radius R.
//! For equal spheres the same μ_r therefore gives half the torque in the former; to convert,
//! μ_r(own radius) = μ_r(R*) · R*/R = μ_r(R*)/2.
//!
//! Dispatch: the world finds the one model all interactions in use share and runs a force loop
//! generic over it (the branch sits outside the loop); only scenes that mix models per material
//! pair go through [`AnyRolling`], which matches per contact.

/// The `params`, `load` and `store` items of a [`RollingModel`] impl: the spec variant holding the
/// parameters, and the history variant (or `none` for a model without history).
macro_rules! rolling_boilerplate {
    ($variant:ident, $params:ty, none) => {
        type Params = $params;
        type History = ();
        #[inline(always)]
        fn params(spec: &RollingSpec) -> Option<&$params> {
            match spec {
                RollingSpec::$variant(p) => Some(p),
                _ => None,
            }
        }
        #[inline(always)]
        fn load(_: &RollingHistory) {}
        #[inline(always)]
        fn store(_: ()) -> RollingHistory {
            RollingHistory::None
        }
    };
    ($variant:ident, $params:ty, $hist:ident($htype:ty)) => {
        type Params = $params;
        type History = $htype;
        #[inline(always)]
        fn params(spec: &RollingSpec) -> Option<&$params> {
            match spec {
                RollingSpec::$variant(p) => Some(p),
                _ => None,
            }
        }
        #[inline(always)]
        fn load(h: &RollingHistory) -> $htype {
            match h {
                RollingHistory::$hist(x) => *x,
                _ => <$htype>::default(),
            }
        }
        #[inline(always)]
        fn store(h: $htype) -> RollingHistory {
            RollingHistory::$hist(h)
        }
    };
}

mod epsd;
mod history;
mod registry;
mod slider;
pub mod type_a;
pub mod type_b;
pub mod type_c;
pub mod type_c_modified;
pub mod type_d;
pub mod type_e;
pub mod type_f;

use crate::real::{Coef, Real, Vector};
pub use epsd::{EpsdHistory, EpsdParams, HasUnit, RollingStiffness};
pub use history::{PairHistories, RollingHistory, Springs, Stored};
pub use registry::{ModelInfo, ParamInfo, ParamValue, REGISTRY};
pub use slider::{SliderHistory, SliderParams};

/// The two bodies of a contact (of each lane's), as the rolling models see them.
#[derive(Debug, Clone, Copy)]
pub struct Bodies<T: Real = f64> {
    /// ω_i, rad/s.
    pub omega_i: T::V,
    /// ω_j, rad/s (the wall's angular velocity at walls).
    pub omega_j: T::V,
    /// R_i, m.
    pub radius_i: T,
    /// R_j, m (∞ at walls).
    pub radius_j: T,
    /// m_i, kg.
    pub mass_i: T,
    /// m_j, kg (∞ at walls).
    pub mass_j: T,
    /// I_i, kg·m².
    pub inertia_i: T,
    /// I_j, kg·m² (∞ at walls).
    pub inertia_j: T,
    /// Whether j is a wall (in every lane: wall contacts are evaluated one at a time).
    pub wall: bool,
}

/// What a rolling model sees of a contact, or of one per lane (the bodies' fields read
/// through `Deref`).
#[derive(Debug, Clone, Copy)]
pub struct RollingInput<T: Real = f64> {
    /// Unit normal n (from j, or the wall, to i).
    pub normal: T::V,
    /// The two bodies.
    pub bodies: Bodies<T>,
    /// R_r: R* for a pair, R_i at a wall, m.
    pub radius: T,
    /// m*, kg.
    pub mass: T,
    /// F_N = max(0, F_n·n), N.
    pub normal_load: T,
    /// k_n = F_el/δ, N/m.
    pub normal_stiffness: T,
    /// Tangential stiffness S_t, N/m.
    pub tangential_stiffness: T,
    /// Time the springs advance by, s.
    pub dt: T,
}

impl<T: Real> std::ops::Deref for RollingInput<T> {
    type Target = Bodies<T>;
    fn deref(&self) -> &Bodies<T> {
        &self.bodies
    }
}

impl<T: Real> RollingInput<T> {
    /// ω_r: the rolling part of ω_i − ω_j.
    #[inline(always)]
    pub fn relative_rolling(&self) -> T::V {
        rolling_part::<T>(&(self.omega_i - self.omega_j), &self.normal)
    }

    /// Lane `l`, as one contact.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> RollingInput {
        let b = &self.bodies;
        RollingInput {
            normal: self.normal.lane(l),
            bodies: Bodies {
                omega_i: b.omega_i.lane(l),
                omega_j: b.omega_j.lane(l),
                radius_i: b.radius_i.lane(l),
                radius_j: b.radius_j.lane(l),
                mass_i: b.mass_i.lane(l),
                mass_j: b.mass_j.lane(l),
                inertia_i: b.inertia_i.lane(l),
                inertia_j: b.inertia_j.lane(l),
                wall: b.wall,
            },
            radius: self.radius.lane(l),
            mass: self.mass.lane(l),
            normal_load: self.normal_load.lane(l),
            normal_stiffness: self.normal_stiffness.lane(l),
            tangential_stiffness: self.tangential_stiffness.lane(l),
            dt: self.dt.lane(l),
        }
    }
}

/// The rolling part (perpendicular to n) of an angular velocity.
#[inline(always)]
pub fn rolling_part<T: Real>(w: &T::V, n: &T::V) -> T::V {
    crate::real::tangential_part::<T>(w, n)
}

/// Torques of a rolling model (of a contact, or one per lane), N·m.
#[derive(Debug, Clone, Copy)]
pub struct RollingTorque<T: Real = f64> {
    /// On particle i.
    pub on_i: T::V,
    /// On particle j (ignored at walls).
    pub on_j: T::V,
}

impl<T: Real> Default for RollingTorque<T> {
    fn default() -> Self {
        RollingTorque { on_i: T::V::zeros(), on_j: T::V::zeros() }
    }
}

impl PartialEq for RollingTorque {
    fn eq(&self, o: &RollingTorque) -> bool {
        self.on_i == o.on_i && self.on_j == o.on_j
    }
}

impl<T: Real> RollingTorque<T> {
    /// M on i and the reaction −M on j.
    #[inline(always)]
    pub fn pair(m: T::V) -> Self {
        RollingTorque { on_i: m, on_j: -m }
    }
}

/// A rolling-resistance model: parameters and per-contact input in, typed history updated,
/// torque out. Implementations are zero-sized markers used as generic parameters.
///
/// The model's law, [`RollingModel::law`], is written once for one contact and for several
/// side by side ([`crate::real`]); [`RollingModel::torque`] is its one-contact form.
pub trait RollingModel: Send + Sync {
    /// Coefficients.
    type Params: Copy + std::fmt::Debug;
    /// Per-contact state.
    type History: Springs;
    /// The parameters in `spec`, if it is this model.
    fn params(spec: &RollingSpec) -> Option<&Self::Params>;
    /// Reads the typed history (a history of another model starts afresh).
    fn load(h: &RollingHistory) -> Self::History;
    /// Wraps the typed history.
    fn store(h: Self::History) -> RollingHistory;
    /// The torques of each lane's contact, its springs `h` updated.
    fn law<T: Real>(p: &Coef<'_, T, Self::Params>, c: &RollingInput<T>, h: &mut <Self::History as Springs>::Regs<T>) -> RollingTorque<T>;
    /// Evaluates the torque of one contact and updates its history.
    #[inline(always)]
    fn torque(p: &Self::Params, c: &RollingInput, h: &mut Self::History) -> RollingTorque {
        let mut regs = Self::History::gather::<f64>([&*h]);
        let t = Self::law(&Coef::of(p), c, &mut regs);
        Self::History::scatter::<f64>(regs, &mut [h]);
        t
    }
    /// Elastic energy held by the history's springs after an update, J (0 for models without
    /// springs). Used by the energy ledger only.
    #[inline(always)]
    fn stored_energy(_p: &Self::Params, _c: &RollingInput, _h: &Self::History) -> f64 {
        0.0
    }
    /// Whether the force loop evaluates this model's contacts side by side (every model but
    /// the per-contact dispatch of mixed models, [`AnyRolling`]).
    const HAS_LANES: bool = true;
}

/// What μ_r is multiplied by to give the torque arm of a model's cap (SPEC §5; the issue on
/// the seed's conventions): the contact's radius (the default: μ_r R F_N, μ_r dimensionless, or
/// s/m for model B) or nothing (μ_r F_N: μ_r is itself the arm, a length in m, or s for model B),
/// as the seed paper's group-D equation has it. In every model the product μ_r·R that the
/// default reading forms is replaced by μ_r (see `docs/rolling_models.md`): A, C, C-modified, D
/// cap the torque at μ_r F_N; B's torque is μ_r F_N R_r ω_r; E and F cap the rolling force at
/// μ_r F_N / R_r (so the torque at μ_r F_N); the `ai2011` stiffness becomes 2.25 k_n μ_r².
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum MuUnit {
    /// μ_r multiplies the radius (dimensionless; s/m for B).
    #[default]
    PerRadius,
    /// μ_r is the arm itself (m; s for B).
    Length,
}

impl MuUnit {
    /// The names users type for `mu_r_unit` (B: `s/m`, `s`).
    pub fn keys(model: &str) -> [&'static str; 2] {
        if model == "B" {
            ["s/m", "s"]
        } else {
            ["1", "m"]
        }
    }

    /// The radius that μ_r multiplies: `r`, or 1 for a length (exactly: x·1 = x in floats, so
    /// the default reading keeps its bits).
    #[inline(always)]
    pub fn arm_radius(self, r: f64) -> f64 {
        match self {
            MuUnit::PerRadius => r,
            MuUnit::Length => 1.0,
        }
    }
}

/// Parameters of model A, B or D: one coefficient μ_r.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrictionParams {
    /// μ_r (dimensionless for A and D; s/m for B; m, or s for B, with [`MuUnit::Length`]).
    pub mu_r: f64,
    /// What μ_r multiplies.
    pub unit: MuUnit,
}

impl epsd::HasUnit for FrictionParams {
    fn unit(&self) -> MuUnit {
        self.unit
    }
}

/// The rolling-resistance model of a material pair, with its coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum RollingSpec {
    /// No rolling resistance: no torque, no history, no work in the force loop.
    #[default]
    None,
    /// Constant directional torque.
    A(FrictionParams),
    /// Viscous.
    B(FrictionParams),
    /// Elastic-plastic spring-dashpot.
    C(EpsdParams),
    /// EPSD with each particle's own quantities.
    CModified(EpsdParams),
    /// Individual angular velocity.
    D(FrictionParams),
    /// Rolling-velocity spring.
    E(SliderParams),
    /// Spring-dashpot-slider.
    F(SliderParams),
}

/// Which model family a spec is, for picking the force loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RollingKind {
    /// `none`.
    None,
    /// `A`.
    A,
    /// `B`.
    B,
    /// `C`.
    C,
    /// `C-modified`.
    CModified,
    /// `D`.
    D,
    /// `E`.
    E,
    /// `F`.
    F,
    /// Different models for different material pairs.
    Mixed,
}

impl RollingSpec {
    /// The keys users can type, in the order they are documented.
    pub const KEYS: &'static [&'static str] = &["none", "A", "B", "C", "C-modified", "D", "E", "F"];

    /// Looks a model up by its key with default parameters where it has them (`none` only
    /// takes no parameters; the others need `mu_r`).
    pub fn from_key(key: &str) -> crate::Result<Self> {
        registry::build(key, &[])
    }

    /// Builds a model from its key and named parameters (see [`REGISTRY`]).
    pub fn build(key: &str, params: &[(String, ParamValue)]) -> crate::Result<Self> {
        registry::build(key, params)
    }

    /// The model's key.
    pub fn key(&self) -> &'static str {
        match self {
            RollingSpec::None => "none",
            RollingSpec::A(_) => "A",
            RollingSpec::B(_) => "B",
            RollingSpec::C(_) => "C",
            RollingSpec::CModified(_) => "C-modified",
            RollingSpec::D(_) => "D",
            RollingSpec::E(_) => "E",
            RollingSpec::F(_) => "F",
        }
    }

    /// Whether every coefficient is finite and ≥ 0 (k_roll and γ_roll > 0 where given), as the
    /// registry requires of a model it builds; the first offender is named.
    pub fn check(&self) -> crate::Result<()> {
        let mut named: Vec<(&str, f64)> = Vec::new();
        let strict = |v: Option<f64>| v.map(|x| if x > 0.0 { x } else { f64::NAN });
        match self {
            RollingSpec::None => {}
            RollingSpec::A(p) | RollingSpec::B(p) | RollingSpec::D(p) => named.push(("mu_r", p.mu_r)),
            RollingSpec::C(p) | RollingSpec::CModified(p) => named.extend([("mu_r", p.mu_r), ("eta_r", p.eta_r), ("j_n", p.j_n)]),
            RollingSpec::E(p) | RollingSpec::F(p) => {
                named.extend([("mu_r", p.mu_r), ("eta_r", p.eta_r)]);
                named.extend(strict(p.k_roll).map(|k| ("k_roll", k)));
                named.extend(strict(p.gamma_roll).map(|g| ("gamma_roll", g)));
            }
        }
        match named.into_iter().find(|&(_, v)| !(v.is_finite() && v >= 0.0)) {
            Some((name, v)) => Err(crate::DemError::param(name, v, "must be finite and >= 0")),
            None => Ok(()),
        }
    }

    /// The model family.
    pub fn kind(&self) -> RollingKind {
        match self {
            RollingSpec::None => RollingKind::None,
            RollingSpec::A(_) => RollingKind::A,
            RollingSpec::B(_) => RollingKind::B,
            RollingSpec::C(_) => RollingKind::C,
            RollingSpec::CModified(_) => RollingKind::CModified,
            RollingSpec::D(_) => RollingKind::D,
            RollingSpec::E(_) => RollingKind::E,
            RollingSpec::F(_) => RollingKind::F,
        }
    }
}

/// No rolling resistance.
#[derive(Debug, Clone, Copy)]
pub struct NoRolling;

impl RollingModel for NoRolling {
    type Params = ();
    type History = ();
    #[inline(always)]
    fn params(_: &RollingSpec) -> Option<&()> {
        Some(&())
    }
    #[inline(always)]
    fn load(_: &RollingHistory) {}
    #[inline(always)]
    fn store(_: ()) -> RollingHistory {
        RollingHistory::None
    }
    #[inline(always)]
    fn law<T: Real>(_: &Coef<'_, T, ()>, _: &RollingInput<T>, _: &mut ()) -> RollingTorque<T> {
        RollingTorque::default()
    }
}

/// Per-contact dispatch, for scenes whose material pairs use different models.
#[derive(Debug, Clone, Copy)]
pub struct AnyRolling;

fn energy_of<M: RollingModel>(p: &M::Params, c: &RollingInput, h: &RollingHistory) -> f64 {
    M::stored_energy(p, c, &M::load(h))
}

fn eval<M: RollingModel>(p: &M::Params, c: &RollingInput, h: &mut RollingHistory) -> RollingTorque {
    let mut typed = M::load(h);
    let t = M::torque(p, c, &mut typed);
    *h = M::store(typed);
    t
}

impl RollingModel for AnyRolling {
    type Params = RollingSpec;
    type History = RollingHistory;
    #[inline]
    fn params(spec: &RollingSpec) -> Option<&RollingSpec> {
        Some(spec)
    }
    #[inline]
    fn load(h: &RollingHistory) -> RollingHistory {
        *h
    }
    #[inline]
    fn store(h: RollingHistory) -> RollingHistory {
        h
    }
    /// Each lane's own model, one lane at a time (the force loop runs mixed models one contact
    /// at a time: this is for completeness).
    fn law<T: Real>(p: &Coef<'_, T, RollingSpec>, c: &RollingInput<T>, h: &mut T::Arr<RollingHistory>) -> RollingTorque<T> {
        let mut out = T::arr(|_| RollingTorque::default());
        for l in 0..T::LANES {
            out[l] = Self::torque(p.each[l], &c.lane(l), &mut h[l]);
        }
        RollingTorque { on_i: T::V::from_fn(|l| out[l].on_i), on_j: T::V::from_fn(|l| out[l].on_j) }
    }
    const HAS_LANES: bool = false;
    fn torque(spec: &RollingSpec, c: &RollingInput, h: &mut RollingHistory) -> RollingTorque {
        match spec {
            RollingSpec::None => {
                *h = RollingHistory::None;
                RollingTorque::default()
            }
            RollingSpec::A(p) => eval::<type_a::TypeA>(p, c, h),
            RollingSpec::B(p) => eval::<type_b::TypeB>(p, c, h),
            RollingSpec::C(p) => eval::<type_c::TypeC>(p, c, h),
            RollingSpec::CModified(p) => eval::<type_c_modified::TypeCModified>(p, c, h),
            RollingSpec::D(p) => eval::<type_d::TypeD>(p, c, h),
            RollingSpec::E(p) => eval::<type_e::TypeE>(p, c, h),
            RollingSpec::F(p) => eval::<type_f::TypeF>(p, c, h),
        }
    }
    fn stored_energy(spec: &RollingSpec, c: &RollingInput, h: &RollingHistory) -> f64 {
        match spec {
            RollingSpec::None | RollingSpec::A(_) | RollingSpec::B(_) | RollingSpec::D(_) => 0.0,
            RollingSpec::C(p) => energy_of::<type_c::TypeC>(p, c, h),
            RollingSpec::CModified(p) => energy_of::<type_c_modified::TypeCModified>(p, c, h),
            RollingSpec::E(p) => energy_of::<type_e::TypeE>(p, c, h),
            RollingSpec::F(p) => energy_of::<type_f::TypeF>(p, c, h),
        }
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::*;
    pub use crate::math::Vec3;

    /// A pair of equal spheres (R = 5 mm, ρ = 2500) pressed with F_N = 1 N along n = z.
    pub fn pair_input(omega_i: Vec3, omega_j: Vec3, dt: f64) -> RollingInput {
        let r = 0.005;
        let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        RollingInput {
            normal: Vec3::z(),
            bodies: Bodies {
                omega_i,
                omega_j,
                radius_i: r,
                radius_j: r,
                mass_i: m,
                mass_j: m,
                inertia_i: 0.4 * m * r * r,
                inertia_j: 0.4 * m * r * r,
                wall: false,
            },
            radius: r / 2.0,
            mass: m / 2.0,
            normal_load: 1.0,
            normal_stiffness: 1e4,
            tangential_stiffness: 8e3,
            dt,
        }
    }

    /// Evaluates a model once from a fresh history.
    pub fn once<M: RollingModel>(p: &M::Params, c: &RollingInput) -> RollingTorque {
        let mut h = M::History::default();
        M::torque(p, c, &mut h)
    }

    /// The checks every model passes: no torque without rolling; twist about n is free;
    /// the torque on i opposes i's rolling.
    pub fn common_checks<M: RollingModel>(p: &M::Params) {
        let zero = once::<M>(p, &pair_input(Vec3::zeros(), Vec3::zeros(), 1e-5));
        assert_eq!(zero, RollingTorque::default(), "zero torque at zero rolling");
        let twist = once::<M>(p, &pair_input(Vec3::new(0.0, 0.0, 30.0), Vec3::new(0.0, 0.0, -30.0), 1e-5));
        assert_eq!(twist, RollingTorque::default(), "twist about n is not resisted");
        let w = Vec3::new(3.0, -2.0, 0.0);
        let t = once::<M>(p, &pair_input(w, -w, 1e-5));
        assert!(t.on_i.dot(&w) < 0.0, "torque on i opposes rolling: {:?}", t.on_i);
        assert!(t.on_j.dot(&(-w)) < 0.0, "torque on j opposes its rolling: {:?}", t.on_j);
    }
}

#[cfg(test)]
mod mu_r_unit_tests {
    use super::test_support::*;
    use super::*;

    /// The torque of every model after `steps` steps of steady rolling from a fresh history.
    fn run(spec: &RollingSpec, c: &RollingInput, steps: usize) -> RollingTorque {
        let mut h = RollingHistory::default();
        let mut t = RollingTorque::default();
        for _ in 0..steps {
            t = AnyRolling::torque(spec, c, &mut h);
        }
        t
    }

    /// μ_r given as a length ℓ gives, in every model, the torque of the dimensionless reading
    /// with μ_r = ℓ/R, where R is the radius that model multiplies μ_r by (R_r for A, B, C, E, F;
    /// each particle's own R_p for C-modified and D, checked on a pair of unequal spheres whose
    /// R_p differ, so the two readings cannot be the same by a shared factor).
    #[test]
    fn a_length_is_the_per_radius_reading_divided_by_the_radius_the_model_uses() {
        let text = |t: &str| ("mu_r_unit".to_string(), ParamValue::Text(t.into()));
        let num = |n: &str, x: f64| (n.to_string(), ParamValue::Number(x));
        let ell = 7e-4;
        let w = Vec3::new(3.0, -2.0, 0.0);
        for key in ["A", "B", "C", "E", "F"] {
            let c = pair_input(w, -w, 1e-5);
            let len = RollingSpec::build(key, &[num("mu_r", ell), text(MuUnit::keys(key)[1])]).unwrap();
            let per = RollingSpec::build(key, &[num("mu_r", ell / c.radius)]).unwrap();
            let (a, b) = (run(&len, &c, 2000), run(&per, &c, 2000));
            for (x, y) in [(a.on_i, b.on_i), (a.on_j, b.on_j)] {
                assert!((x - y).norm() <= 1e-12 * y.norm().max(1e-30), "{key}: {x:?} against {y:?}");
            }
            assert!(a.on_i.norm() > 0.0, "{key} gives a torque");
        }
        for key in ["C-modified", "D"] {
            // j is twice i's size: the per-radius reading would need μ_r = ℓ/R_i on i and ℓ/R_j on j.
            let mut c = pair_input(w, -w, 1e-5);
            c.bodies.radius_j = 2.0 * c.bodies.radius_i;
            c.bodies.mass_j *= 8.0;
            c.bodies.inertia_j *= 32.0;
            let len = RollingSpec::build(key, &[num("mu_r", ell), text("m")]).unwrap();
            let a = run(&len, &c, 20000);
            for (torque, r) in [(a.on_i, c.radius_i), (a.on_j, c.radius_j)] {
                let per = RollingSpec::build(key, &[num("mu_r", ell / r)]).unwrap();
                let b = run(&per, &c, 20000);
                let want = if r == c.radius_i { b.on_i } else { b.on_j };
                assert!((torque - want).norm() <= 1e-12 * want.norm(), "{key}: {torque:?} against {want:?}");
                // Saturated: the cap is ℓ F_N whatever the radius.
                assert!((torque.norm() - ell * c.normal_load).abs() < 1e-12, "{key}: |M| = {} against ℓ F_N = {}", torque.norm(), ell);
            }
        }
    }
}
