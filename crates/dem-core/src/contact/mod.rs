//! Contact laws: the call order normal → tangential → rolling is written once, in [`resolve`].
//!
//! Frames and signs (SPEC §2): n points from j to i (from the wall into the particle), the
//! overlap is δ = R_i + R_j − |x_i − x_j|, the relative velocity at the contact point is
//! v = (v_i + ω_i × r_i) − (v_j + ω_j × r_j). Forces returned act on i; j receives the opposite.

pub mod cohesion;
pub mod lanes;
pub mod normal;
pub mod pair;
pub mod rolling;
pub mod tangential;

use crate::material::EffectiveModuli;
use crate::math::Vec3;
use crate::real::{Coef, Mask, Real, Vector};
pub use cohesion::Cohesion;
pub use normal::NormalModel;
pub use rolling::{RollingHistory, RollingModel, RollingSpec, Springs};
use tangential::mindlin::{self, TangentialHistory};

/// Coefficients of one material pair, compiled once per step from the interaction table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    /// E* and G*.
    pub moduli: EffectiveModuli,
    /// β of the restitution (≤ 0).
    pub beta: f64,
    /// Sliding friction μ_s.
    pub friction: f64,
    /// Normal law.
    pub normal: NormalModel,
    /// Clip attractive normal force.
    pub no_tension: bool,
    /// Rolling model.
    pub rolling: RollingSpec,
    /// Adhesion.
    pub cohesion: Cohesion,
}

/// Everything a contact remembers between steps.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ContactHistory {
    /// Tangential spring (Mindlin).
    pub tangential: TangentialHistory,
    /// Rolling springs, typed by model.
    pub rolling: RollingHistory,
}

/// Geometry and kinematics of a contact (or one per lane), built by the caller (pair or wall).
#[derive(Debug, Clone, Copy)]
pub struct ContactInput<T: Real = f64> {
    /// Unit normal n, from j (or the wall) to i.
    pub normal: T::V,
    /// Overlap δ > 0, m.
    pub overlap: T,
    /// Lever arm r_i = x_c − x_i, m.
    pub lever_i: T::V,
    /// Lever arm r_j = x_c − x_j, m (unused for walls).
    pub lever_j: T::V,
    /// Relative velocity at the contact point, m/s.
    pub velocity: T::V,
    /// R*, m.
    pub radius: T,
    /// m*, kg.
    pub mass: T,
    /// The two bodies (for rolling resistance).
    pub bodies: rolling::Bodies<T>,
}

/// What one contact exerts.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ContactForces {
    /// Normal force on i, N.
    pub normal_force: Vec3,
    /// Tangential force on i, N.
    pub tangential_force: Vec3,
    /// Torque on i, N·m.
    pub torque_i: Vec3,
    /// Torque on j, N·m.
    pub torque_j: Vec3,
    /// The rolling-resistance part of `torque_i`, N·m.
    pub rolling_torque_i: Vec3,
    /// The rolling-resistance part of `torque_j`, N·m.
    pub rolling_torque_j: Vec3,
}

impl ContactForces {
    /// Total force on i, N.
    #[inline]
    pub fn force(&self) -> Vec3 {
        self.normal_force + self.tangential_force
    }
}

/// The internals of one evaluation that the energy ledger needs (see [`crate::energy`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactDetail {
    /// Normal velocity v·n (positive = separating), m/s.
    pub normal_velocity: f64,
    /// Elastic normal force along n, N.
    pub normal_elastic: f64,
    /// Total normal force along n (after the no-tension clip), N.
    pub normal_total: f64,
    /// Elastic normal energy at this overlap, J.
    pub normal_energy: f64,
    /// Tangential relative velocity, m/s.
    pub tangential_velocity: Vec3,
    /// Tangential dashpot γ_t, N·s/m.
    pub tangential_damping: f64,
    /// S_t, N/m.
    pub tangential_stiffness: f64,
    /// |ξ|² carried in and after the update, m².
    pub spring_loaded_sq: f64,
    /// See `spring_loaded_sq`.
    pub spring_final_sq: f64,
    /// Whether the contact slid in this update.
    pub slipped: bool,
    /// Elastic energy of the rolling springs after the update, J.
    pub rolling_energy: f64,
}

/// Evaluates one contact: normal, then tangential (with history update), then rolling with
/// model `R` (the world picks `R` once per step; see [`rolling`]).
///
/// `dt` is the time the springs advance by (the step, or 0 for an in-place re-evaluation).
#[inline(always)]
pub fn resolve<R: RollingModel>(p: &PairParams, c: &ContactInput, hist: &mut ContactHistory, dt: f64) -> ContactForces {
    resolve_history::<R, false>(p, c, hist, dt).0
}

/// [`resolve_detailed`] on a [`ContactHistory`] (the form walls and callers keep): the rolling
/// state is read as model `R`'s and written back only where `R` applies to this pair.
#[inline(always)]
pub fn resolve_history<R: RollingModel, const E: bool>(p: &PairParams, c: &ContactInput, hist: &mut ContactHistory, dt: f64) -> (ContactForces, ContactDetail) {
    resolve_history_in::<R, E, true>(p, c, hist, dt)
}

/// [`resolve_history`] in a loop that knows whether any pair of its scene adheres (`C`; see
/// [`law`]).
#[inline(always)]
pub(crate) fn resolve_history_in<R: RollingModel, const E: bool, const C: bool>(
    p: &PairParams,
    c: &ContactInput,
    hist: &mut ContactHistory,
    dt: f64,
) -> (ContactForces, ContactDetail) {
    let mut rolling = R::load(&hist.rolling);
    let out = resolve_detailed_in::<R, E, C>(p, c, &mut hist.tangential, &mut rolling, dt);
    if R::params(&p.rolling).is_some() {
        hist.rolling = R::store(rolling);
    }
    out
}

/// What [`law`] gives for each lane's contact: the forces and torques, and the quantities the
/// energy ledger reads (which cost nothing when unread).
#[derive(Debug, Clone, Copy)]
pub struct LawOutput<T: Real> {
    /// Normal force along n (after the no-tension clip), N.
    pub normal_force: T,
    /// Its conservative part (elastic and adhesive), N.
    pub normal_elastic: T,
    /// The normal load of the Coulomb limit and the rolling models (≥ 0), N.
    pub normal_load: T,
    /// The normal stiffness the rolling models read (F_el/δ of the repulsive part), N/m.
    pub normal_stiffness: T,
    /// v·n, m/s.
    pub normal_velocity: T,
    /// The tangential update.
    pub tangential: mindlin::TangentialOutput<T>,
    /// Tangential relative velocity, m/s.
    pub tangential_velocity: T::V,
    /// S_t, N/m.
    pub tangential_stiffness: T,
    /// γ_t, N·s/m.
    pub tangential_damping: T,
    /// The rolling torques.
    pub rolling: rolling::RollingTorque<T>,
    /// Torque on i (the tangential force's and the rolling one), N·m.
    pub torque_i: T::V,
    /// Torque on j, N·m.
    pub torque_j: T::V,
}

/// The contact law of each lane's contact: normal (Hertz or Hooke, the no-tension clip), then
/// the Mindlin spring with its Coulomb slider from `spring`, then rolling with model `R` and
/// its springs `rolling` where `rp` is given (the coefficients of `R` in every lane). Written
/// once: the one-contact path and the lanes are this function.
///
/// `C` says whether any pair of the caller's scene may adhere: with `C` false only the copy
/// without adhesion is compiled in (a pair with cohesion must not reach it). Two copies of the
/// law, so the one without adhesion carries none of its code (the lanes take only pairs
/// without adhesion and call that copy, `pair::resolve`). Both copies inlined in one loop cost
/// it registers: the wall loop of the peers' benchmark scene, which has no adhesion, ran about
/// 13 % more instructions.
#[inline(always)]
pub fn law<T: Real, R: RollingModel, const C: bool>(
    p: &Coef<'_, T, PairParams>,
    rp: Option<&Coef<'_, T, R::Params>>,
    c: &ContactInput<T>,
    spring: &T::V,
    rolling: &mut <R::History as Springs>::Regs<T>,
    dt: T,
) -> LawOutput<T> {
    debug_assert!(C || matches!(p.each[0].cohesion, Cohesion::None), "an adhesive pair in a loop compiled without adhesion");
    if !C || matches!(p.each[0].cohesion, Cohesion::None) {
        law_with::<T, R, false>(p, rp, c, spring, rolling, dt)
    } else {
        law_with::<T, R, true>(p, rp, c, spring, rolling, dt)
    }
}

/// [`law`] without (`ADHESION` false) or with the pair's cohesion model.
#[inline(always)]
pub(crate) fn law_with<T: Real, R: RollingModel, const ADHESION: bool>(
    p: &Coef<'_, T, PairParams>,
    rp: Option<&Coef<'_, T, R::Params>>,
    c: &ContactInput<T>,
    spring: &T::V,
    rolling: &mut <R::History as Springs>::Regs<T>,
    dt: T,
) -> LawOutput<T> {
    let n = c.normal;
    let vn = c.velocity.dot(&n);
    let vt = c.velocity - n.scale(vn);
    let model = Coef::<T, NormalModel> { each: T::arr(|l| &p.each[l].normal), one: p.one.map(|q| &q.normal) };
    let input = normal::NormalInput {
        overlap: c.overlap,
        normal_velocity: vn,
        radius: c.radius,
        mass: c.mass,
        youngs: p.num(|q| q.moduli.youngs),
        shear: p.num(|q| q.moduli.shear),
        damping_ratio_t: p.num(|q| q.moduli.damping_ratio_t),
        beta: p.num(|q| q.beta),
    };
    let zero = T::splat(0.0);
    // (Without adhesion the rolling models' stiffness F_el/δ is taken where they read it, so
    // it is not held across the Mindlin update.)
    let (nout, force_n, normal_elastic, normal_load, adhesive_stiffness) = if ADHESION {
        adhesive_normal(p, c, &model, &input)
    } else {
        let nout = normal::evaluate(&model, &input);
        let clip = p.mask(|q| q.no_tension).and(nout.force.lt(zero));
        let force_n = T::select(clip, zero, nout.force);
        (nout, force_n, nout.elastic, force_n.max(zero), zero)
    };
    let stiffness = || if ADHESION { adhesive_stiffness } else { nout.elastic / c.overlap };
    let tout = mindlin::update(
        spring,
        &mindlin::TangentialInput {
            normal: n,
            velocity: vt,
            stiffness: nout.tangential_stiffness,
            damping: nout.tangential_damping,
            friction: p.num(|q| q.friction),
            normal_load,
            dt,
        },
    );
    let ft = tout.force;
    let roll = match rp {
        Some(rp) => {
            let input = rolling::RollingInput {
                normal: n,
                bodies: c.bodies,
                radius: c.radius,
                mass: c.mass,
                normal_load,
                normal_stiffness: stiffness(),
                tangential_stiffness: nout.tangential_stiffness,
                dt,
            };
            R::law(rp, &input, rolling)
        }
        None => rolling::RollingTorque::default(),
    };
    LawOutput {
        normal_force: force_n,
        normal_elastic,
        normal_load,
        normal_stiffness: stiffness(),
        normal_velocity: vn,
        tangential: tout,
        tangential_velocity: vt,
        tangential_stiffness: nout.tangential_stiffness,
        tangential_damping: nout.tangential_damping,
        rolling: roll,
        torque_i: c.lever_i.cross(&ft) + roll.on_i,
        torque_j: c.lever_j.cross(&(-ft)) + roll.on_j,
    }
}

/// The normal part of [`law`] with adhesion: the normal law's output, the normal force (after
/// the no-tension clip on its repulsive part, with the adhesion added), its conservative part,
/// the normal load of the Coulomb limit and the rolling models, and the stiffness they read
/// (see [`cohesion`]).
#[inline(always)]
fn adhesive_normal<T: Real>(
    p: &Coef<'_, T, PairParams>,
    c: &ContactInput<T>,
    model: &Coef<'_, T, NormalModel>,
    input: &normal::NormalInput<T>,
) -> (normal::NormalOutput<T>, T, T, T, T) {
    let zero = T::splat(0.0);
    // (One contact at a time: the lanes take no adhesive pairs, see `pair::lane_coefs`; written
    // for lanes all the same.)
    match p.each[0].cohesion {
        Cohesion::Jkr { .. } => {
            let jkr = |l: usize| {
                let q = p.each[l];
                cohesion::Jkr::new(if let Cohesion::Jkr { work } = q.cohesion { work } else { 0.0 }, c.radius.lane(l), q.moduli.youngs)
            };
            let a = T::from_fn(|l| jkr(l).contact_radius(c.overlap.lane(l)));
            let nout = normal::hertz::evaluate_at_radius(input, a);
            let adhesion = T::from_fn(|l| jkr(l).force_parts(a.lane(l)).1);
            let clip = p.mask(|q| q.no_tension).and(nout.force.lt(zero));
            let force_n = T::select(clip, zero, nout.force) + adhesion;
            let pull = T::from_fn(|l| jkr(l).pull_off_force());
            let kn = T::splat(4.0 / 3.0) * input.youngs * a;
            (nout, force_n, nout.elastic + adhesion, (force_n + T::splat(2.0) * pull).max(zero), kn)
        }
        _ => {
            // SJKR and SJKR2 (and none, which `law` sends elsewhere: its adhesion is 0).
            let nout = normal::evaluate(model, input);
            let clip = p.mask(|q| q.no_tension).and(nout.force.lt(zero));
            let repulsive = T::select(clip, zero, nout.force);
            let coef = Coef::<T, Cohesion> { each: T::arr(|l| &p.each[l].cohesion), one: p.one.map(|q| &q.cohesion) };
            let ci = cohesion::CohesionInput { overlap: c.overlap, radii: [c.bodies.radius_i, c.bodies.radius_j], radius: c.radius, wall: c.bodies.wall };
            let adhesion = cohesion::sjkr_force(&coef, &ci);
            (nout, repulsive + adhesion, nout.elastic + adhesion, repulsive.max(zero), nout.elastic / c.overlap)
        }
    }
}

/// The energy stored in the normal direction of a contact after `law` gave `out`, J: the
/// normal law's (see [`NormalModel::potential`]) and the adhesion's (see [`cohesion`]).
fn normal_potential(p: &PairParams, c: &ContactInput, out: &LawOutput<f64>) -> f64 {
    match p.cohesion {
        Cohesion::None => p.normal.potential(out.normal_elastic, c.overlap),
        Cohesion::Sjkr { .. } | Cohesion::Sjkr2 { .. } => {
            let ci = cohesion::CohesionInput { overlap: c.overlap, radii: [c.bodies.radius_i, c.bodies.radius_j], radius: c.radius, wall: c.bodies.wall };
            p.normal.potential(out.normal_stiffness * c.overlap, c.overlap) + cohesion::sjkr_potential(&p.cohesion, &ci)
        }
        Cohesion::Jkr { work } => {
            let j = cohesion::Jkr::new(work, c.radius, p.moduli.youngs);
            j.potential(j.contact_radius(c.overlap))
        }
    }
}

/// [`resolve`] on the typed histories (the force loop's flat buffers), also returning what the
/// energy ledger needs when `E` is true (when false the detail is left at its default and
/// nothing extra is computed).
#[inline(always)]
pub fn resolve_detailed<R: RollingModel, const E: bool>(
    p: &PairParams,
    c: &ContactInput,
    tangential: &mut TangentialHistory,
    rolling: &mut R::History,
    dt: f64,
) -> (ContactForces, ContactDetail) {
    resolve_detailed_in::<R, E, true>(p, c, tangential, rolling, dt)
}

/// [`resolve_detailed`] in a loop that knows whether any pair of its scene adheres (`C`; see
/// [`law`]).
#[inline(always)]
pub(crate) fn resolve_detailed_in<R: RollingModel, const E: bool, const C: bool>(
    p: &PairParams,
    c: &ContactInput,
    tangential: &mut TangentialHistory,
    rolling: &mut R::History,
    dt: f64,
) -> (ContactForces, ContactDetail) {
    let rp = R::params(&p.rolling).map(Coef::of);
    let mut springs = R::History::gather::<f64>([&*rolling]);
    let out = law::<f64, R, C>(&Coef::of(p), rp.as_ref(), c, &tangential.spring, &mut springs, dt);
    if rp.is_some() {
        R::History::scatter::<f64>(springs, &mut [&mut *rolling]);
    }
    tangential.spring = out.tangential.spring;
    let forces = ContactForces {
        normal_force: c.normal * out.normal_force,
        tangential_force: out.tangential.force,
        torque_i: out.torque_i,
        torque_j: out.torque_j,
        rolling_torque_i: out.rolling.on_i,
        rolling_torque_j: out.rolling.on_j,
    };
    if !E {
        return (forces, ContactDetail::default());
    }
    let rolling_energy = match R::params(&p.rolling) {
        Some(rp) => {
            let input = rolling::RollingInput {
                normal: c.normal,
                bodies: c.bodies,
                radius: c.radius,
                mass: c.mass,
                normal_load: out.normal_load,
                normal_stiffness: out.normal_stiffness,
                tangential_stiffness: out.tangential_stiffness,
                dt,
            };
            R::stored_energy(rp, &input, rolling)
        }
        None => 0.0,
    };
    let detail = ContactDetail {
        normal_velocity: out.normal_velocity,
        normal_elastic: out.normal_elastic,
        normal_total: out.normal_force,
        normal_energy: normal_potential(p, c, &out),
        tangential_velocity: out.tangential_velocity,
        tangential_damping: out.tangential_damping,
        tangential_stiffness: out.tangential_stiffness,
        spring_loaded_sq: out.tangential.loaded_sq,
        spring_final_sq: tangential.spring.norm_squared(),
        slipped: out.tangential.slipped,
        rolling_energy,
    };
    (forces, detail)
}
