//! Particle-pair contacts: the geometry of two touching spheres, then the contact law
//! ([`super::law`]), for one pair or one per lane.
//!
//! The force loop evaluates a pair alone ([`contact`] with `f64`, the form the energy ledger
//! reads) or several side by side ([`resolve`] with a lane type of [`super::lanes`]); both are
//! the same functions, so the lanes give the bits of the pairs one by one (tested below for
//! every rolling model, both normal laws, two and four lanes).

use super::rolling::{Bodies, RollingModel, Springs};
use super::tangential::mindlin::TangentialHistory;
use super::{law_with, Cohesion, ContactInput, PairParams};
use crate::real::{Coef, Mask, Real, Vector};

/// Two particles of a pair (of each lane's): their positions, velocities and constants.
#[derive(Debug, Clone, Copy)]
pub struct PairBodies<T: Real> {
    /// x_i, x_j, m.
    pub position: [T::V; 2],
    /// |x_i − x_j|, m (the contact test's, so the chain does not start with a root).
    pub dist: T,
    /// v_i, v_j, m/s.
    pub velocity: [T::V; 2],
    /// ω_i, ω_j, rad/s.
    pub angular_velocity: [T::V; 2],
    /// R_i, R_j, m.
    pub radius: [T; 2],
    /// m_i, m_j, kg.
    pub mass: [T; 2],
    /// I_i, I_j, kg·m².
    pub inertia: [T; 2],
}

/// What each pair exerts: the force on i (j receives the opposite) and the torques on i and
/// on j.
#[derive(Debug, Clone, Copy)]
pub struct PairOutput<T: Real> {
    /// Force on i, N.
    pub force: T::V,
    /// Torque on i, N·m.
    pub torque_i: T::V,
    /// Torque on j, N·m.
    pub torque_j: T::V,
}

/// The geometry of spheres at `xi` and `xj` of radii `ri`, `rj`, `dist` = |x_i − x_j| apart:
/// whether they touch (δ > 0, distinct centres), the overlap δ = R_i + R_j − |x_i − x_j|, the
/// unit normal from j to i and the contact point midway into the overlap.
#[inline(always)]
pub fn geometry<T: Real>(xi: &T::V, xj: &T::V, ri: T, rj: T, dist: T) -> (T::Mask, T, T::V, T::V) {
    let d = *xi - *xj;
    let (touching, overlap) = touch(ri, rj, dist);
    let n = d.scale(T::splat(1.0) / dist);
    (touching, overlap, n, *xi - n.scale(ri - T::splat(0.5) * overlap))
}

/// Whether spheres of radii `ri`, `rj` whose centres are `dist` apart touch (δ > 0, distinct
/// centres), and their overlap δ (the contact test and the contact: the same bits).
#[inline(always)]
pub fn touch<T: Real>(ri: T, rj: T, dist: T) -> (T::Mask, T) {
    let overlap = ri + rj - dist;
    let zero = T::splat(0.0);
    (overlap.gt(zero).and(dist.eq(zero).not()), overlap)
}

/// |x_i − x_j| (of each lane's pair).
#[inline(always)]
pub fn distance<T: Real>(xi: &T::V, xj: &T::V) -> T {
    (*xi - *xj).norm_squared().sqrt()
}

/// The contact of each lane's pair (id i < id j): the [`geometry`], the lever arms and the
/// relative velocity at the contact point; and the lanes whose spheres touch.
#[inline(always)]
pub fn contact<T: Real>(c: &PairBodies<T>) -> (T::Mask, ContactInput<T>) {
    let ([xi, xj], [ri, rj]) = (c.position, c.radius);
    let (touching, overlap, n, point) = geometry(&xi, &xj, ri, rj, c.dist);
    let lever_i = point - xi;
    let lever_j = point - xj;
    let ([vi, vj], [wi, wj]) = (c.velocity, c.angular_velocity);
    let velocity = (vi + wi.cross(&lever_i)) - (vj + wj.cross(&lever_j));
    let [mi, mj] = c.mass;
    let input = ContactInput {
        normal: n,
        overlap,
        lever_i,
        lever_j,
        velocity,
        radius: ri * rj / (ri + rj),
        mass: mi * mj / (mi + mj),
        bodies: Bodies {
            omega_i: wi,
            omega_j: wj,
            radius_i: ri,
            radius_j: rj,
            mass_i: mi,
            mass_j: mj,
            inertia_i: c.inertia[0],
            inertia_j: c.inertia[1],
            wall: false,
        },
    };
    (touching, input)
}

/// The coefficients of rolling model `R` in every lane's pair, if the lanes can be evaluated
/// side by side: `R` evaluates side by side ([`RollingModel::HAS_LANES`]), every pair uses it,
/// all use one normal law, and none has adhesion (adhesive contacts run one by one, so the lanes
/// carry no code of it).
#[inline(always)]
pub fn lane_coefs<'a, T: Real, R: RollingModel>(p: &Coef<'a, T, PairParams>) -> Option<Coef<'a, T, R::Params>> {
    if !R::HAS_LANES || !p.all(|q| q.normal.same_law(&p.each[0].normal) && matches!(q.cohesion, Cohesion::None)) {
        return None;
    }
    p.part(|q| R::params(&q.rolling))
}

/// The pairs of the lanes (`rp` from [`lane_coefs`]): the histories are read from `prev` (the
/// accepted ones) and the updated ones written to `next`. A lane whose spheres do not touch
/// gets no force and fresh histories, as one pair would.
#[inline(always)]
pub fn resolve<T: Real, R: RollingModel>(
    p: &Coef<'_, T, PairParams>,
    rp: &Coef<'_, T, R::Params>,
    c: &PairBodies<T>,
    prev: T::Arr<&(TangentialHistory, R::History)>,
    next: &mut T::Arr<&mut (TangentialHistory, R::History)>,
    dt: f64,
) -> PairOutput<T> {
    let (touching, input) = contact(c);
    let spring = T::gather(T::arr(|l| &prev[l].0.spring));
    let mut rolling = R::History::gather::<T>(T::arr(|l| &prev[l].1));
    let out = law_with::<T, R, false>(p, Some(rp), &input, &spring, &mut rolling, T::splat(dt));
    let mut pf = PairOutput { force: input.normal.scale(out.normal_force) + out.tangential.force, torque_i: out.torque_i, torque_j: out.torque_j };
    let mut xi_t = out.tangential.spring;
    R::History::scatter::<T>(rolling, &mut T::project(next, |h| &mut h.1));
    let none = touching.not();
    if none.any() {
        let zeros = T::V::zeros();
        pf = PairOutput {
            force: T::V::select(none, zeros, pf.force),
            torque_i: T::V::select(none, zeros, pf.torque_i),
            torque_j: T::V::select(none, zeros, pf.torque_j),
        };
        xi_t = T::V::select(none, zeros, xi_t);
        for l in 0..T::LANES {
            if none.lane(l) {
                next[l].1 = Default::default();
            }
        }
    }
    T::scatter(xi_t, T::project(next, |h| &mut h.0.spring));
    pf
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::lanes::{Simd, F, V, W};
    use crate::contact::normal::hooke::HookeStiffness;
    use crate::contact::normal::NormalModel;
    use crate::contact::resolve_detailed;
    use crate::contact::rolling::type_a::TypeA;
    use crate::contact::rolling::type_b::TypeB;
    use crate::contact::rolling::type_c::TypeC;
    use crate::contact::rolling::type_c_modified::{EpsdPairHistory, TypeCModified};
    use crate::contact::rolling::type_d::TypeD;
    use crate::contact::rolling::type_e::TypeE;
    use crate::contact::rolling::type_f::TypeF;
    use crate::contact::rolling::{EpsdHistory, EpsdParams, FrictionParams, MuUnit, NoRolling, RollingSpec, RollingStiffness, SliderHistory, SliderParams};
    use crate::material::EffectiveModuli;
    use crate::math::Vec3;

    /// The one-pair path, as the force loop's `pair` takes it.
    fn one<R: RollingModel, const N: usize>(p: &PairParams, c: &PairBodies<F<N>>, l: usize, t: &mut TangentialHistory, r: &mut R::History, dt: f64) -> [Vec3; 3]
    where
        W<N>: Simd<N>,
    {
        let lane = |v: [V<N>; 2]| [v[0].lane(l), v[1].lane(l)];
        let num = |v: [F<N>; 2]| [v[0].lane(l), v[1].lane(l)];
        let c1 = PairBodies::<f64> {
            position: lane(c.position),
            dist: c.dist.lane(l),
            velocity: lane(c.velocity),
            angular_velocity: lane(c.angular_velocity),
            radius: num(c.radius),
            mass: num(c.mass),
            inertia: num(c.inertia),
        };
        let (touching, input) = contact(&c1);
        // (As the force loop's `pair`: a JKR contact the contact test kept holds stretched.)
        if !(touching || (p.cohesion.is_jkr() && c1.dist != 0.0)) {
            *t = Default::default();
            *r = Default::default();
            return [Vec3::zeros(); 3];
        }
        let (f, _) = resolve_detailed::<R, false>(p, &input, t, r, dt);
        [f.normal_force + f.tangential_force, f.torque_i, f.torque_j]
    }

    /// A small deterministic generator (xorshift), uniform in [0, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn v(&mut self, s: f64) -> Vec3 {
            Vec3::new(self.next() - 0.5, self.next() - 0.5, self.next() - 0.5) * s
        }
    }

    fn params(rolling: RollingSpec, normal: NormalModel, no_tension: bool) -> PairParams {
        let m = crate::Material::new(7860.0, 5e6, 0.25).unwrap();
        PairParams {
            moduli: EffectiveModuli::of(&m, &m).unwrap(),
            beta: crate::contact::normal::damping_beta(0.75),
            friction: 0.75,
            normal,
            no_tension,
            rolling,
            cohesion: Cohesion::None,
        }
    }

    /// Random pairs (some apart, some sliding, some with tilted or empty springs), many steps:
    /// the lanes give the bits of the pairs one by one. (`p[0]` in every lane, as one shared
    /// reference, when `shared`.)
    fn same_bits<R: RollingModel, const N: usize>(p: [PairParams; N], shared: bool, mut fresh: impl FnMut(&mut Rng) -> R::History)
    where
        R::History: PartialEq + std::fmt::Debug,
        W<N>: Simd<N>,
    {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let p = if shared { [p[0]; N] } else { p };
        let pr: [&PairParams; N] = if shared { [&p[0]; N] } else { std::array::from_fn(|l| &p[l]) };
        let coef = Coef::<F<N>, PairParams>::new(pr);
        assert_eq!(coef.one.is_some(), shared);
        let rp = lane_coefs::<F<N>, R>(&coef).expect("lanes");
        for case in 0..300 {
            let r = F::<N>::from_fn(|_| 0.004 + 0.01 * rng.next());
            let rj = F::<N>::from_fn(|_| 0.004 + 0.01 * rng.next());
            let xi = V::<N>::from_fn(|_| rng.v(0.1));
            // Centre distances from 0.9 to 1.02 of the radii's sum: most touch, some do not.
            let dir = V::<N>::from_fn(|_| rng.v(1.0).normalize());
            let gap = F::<N>::from_fn(|_| 0.9 + 0.12 * rng.next());
            let xj = xi - dir.scale((r + rj) * gap);
            let c = PairBodies {
                position: [xi, xj],
                dist: F::from_fn(|l| (xi.lane(l) - xj.lane(l)).norm()),
                velocity: [V::from_fn(|_| rng.v(2.0)), V::from_fn(|_| rng.v(2.0))],
                angular_velocity: [V::from_fn(|_| rng.v(100.0)), V::from_fn(|_| rng.v(100.0))],
                radius: [r, rj],
                mass: [r * r * r * F::splat(33000.0), rj * rj * rj * F::splat(33000.0)],
                inertia: [r * r * r * r * r * F::splat(13000.0), rj * rj * rj * rj * rj * F::splat(13000.0)],
            };
            // The tangential and rolling histories of each lane, as the force loop keeps them.
            let mut h: [(TangentialHistory, R::History); N] = std::array::from_fn(|l| {
                let spring = match (case + l) % 4 {
                    0 => Vec3::zeros(),
                    1 => rng.v(1e-6),
                    2 => rng.v(1e-3),
                    _ => dir.lane(l) * 1e-5 + rng.v(1e-9),
                };
                (TangentialHistory { spring }, fresh(&mut rng))
            });
            let mut h1 = h;
            for step in 0..3 {
                let dt = if step == 2 { 0.0 } else { 1e-4 };
                let mut hn = h;
                let out = resolve::<F<N>, R>(&coef, &rp, &c, h.each_ref(), &mut hn.each_mut(), dt);
                h = hn;
                for l in 0..N {
                    let (t1, r1) = &mut h1[l];
                    let want = one::<R, N>(&p[l], &c, l, t1, r1, dt);
                    let got = [out.force.lane(l), out.torque_i.lane(l), out.torque_j.lane(l)];
                    for (g, w) in got.iter().zip(&want) {
                        assert_eq!(g.map(f64::to_bits), w.map(f64::to_bits), "{N} lanes, case {case} step {step} lane {l}: {g:?} vs {w:?}");
                    }
                    assert_eq!(h[l].0.spring.map(f64::to_bits), h1[l].0.spring.map(f64::to_bits), "{N} lanes, case {case} lane {l}: spring");
                    assert_eq!(h[l].1, h1[l].1, "{N} lanes, case {case} lane {l}: rolling history");
                }
            }
        }
    }

    /// Whether the four-lane (AVX) form can run here.
    fn four_lanes() -> bool {
        #[cfg(target_arch = "x86_64")]
        return std::arch::is_x86_feature_detected!("avx");
        #[cfg(not(target_arch = "x86_64"))]
        true
    }

    /// Each pair of specs side by side, each alone shared, on two lanes; on four, each run of
    /// four consecutive specs and each alone shared.
    fn every_mix<R: RollingModel>(p: &[PairParams], fresh: impl Fn(&mut Rng) -> R::History + Copy)
    where
        R::History: PartialEq + std::fmt::Debug,
    {
        for a in 0..p.len() {
            for b in 0..p.len() {
                if a != b {
                    same_bits::<R, 2>([p[a], p[b]], false, fresh);
                }
            }
            same_bits::<R, 2>([p[a]; 2], true, fresh);
        }
        if four_lanes() {
            for a in 0..p.len() {
                same_bits::<R, 4>(std::array::from_fn(|l| p[(a + l) % p.len()]), false, fresh);
                same_bits::<R, 4>([p[a]; 4], true, fresh);
            }
        }
    }

    const HERTZ: NormalModel = NormalModel::Hertz;

    /// Every pair of `specs` with the Hertz law (with and without the no-tension clip).
    fn hertz(specs: &[RollingSpec]) -> Vec<PairParams> {
        specs.iter().enumerate().map(|(k, s)| params(*s, HERTZ, k % 2 == 1)).collect()
    }

    fn epsd_specs(wrap: fn(EpsdParams) -> RollingSpec) -> Vec<RollingSpec> {
        let c = |mu_r: f64, eta_r: f64, stiffness, unit| wrap(EpsdParams { mu_r, eta_r, j_n: 0.4, stiffness, unit });
        let (r, l) = (MuUnit::PerRadius, MuUnit::Length);
        vec![
            c(0.0007, 0.0, RollingStiffness::Iwashita, l),
            c(0.05, 0.3, RollingStiffness::Seed, r),
            c(0.3, 0.3, RollingStiffness::Ai2011, r),
            c(0.0, 0.0, RollingStiffness::Iwashita, r),
            c(0.0005, 0.3, RollingStiffness::Ai2011, l),
            c(0.0007, 0.3, RollingStiffness::Seed, l),
        ]
    }

    fn friction_specs(wrap: fn(FrictionParams) -> RollingSpec) -> Vec<RollingSpec> {
        vec![
            wrap(FrictionParams { mu_r: 0.1, unit: MuUnit::PerRadius }),
            wrap(FrictionParams { mu_r: 0.0007, unit: MuUnit::Length }),
            wrap(FrictionParams { mu_r: 0.0, unit: MuUnit::PerRadius }),
        ]
    }

    fn slider_specs(wrap: fn(SliderParams) -> RollingSpec) -> Vec<RollingSpec> {
        let s = |mu_r, k_roll, gamma_roll, unit| wrap(SliderParams { mu_r, k_roll, gamma_roll, eta_r: 0.3, unit });
        vec![
            s(0.1, None, None, MuUnit::PerRadius),
            s(0.0007, Some(5e3), None, MuUnit::Length),
            s(0.05, None, Some(0.01), MuUnit::PerRadius),
            s(0.3, Some(2e3), Some(0.0), MuUnit::Length),
        ]
    }

    fn spring(rng: &mut Rng) -> Vec3 {
        if rng.next() < 0.3 {
            Vec3::zeros()
        } else {
            rng.v(1e-5)
        }
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_without_rolling() {
        every_mix::<NoRolling>(&hertz(&[RollingSpec::None; 2]), |_| ());
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_with_model_c() {
        every_mix::<TypeC>(&hertz(&epsd_specs(RollingSpec::C)), |rng| EpsdHistory { spring: spring(rng) });
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_with_model_c_modified() {
        every_mix::<TypeCModified>(&hertz(&epsd_specs(RollingSpec::CModified)), |rng| EpsdPairHistory {
            i: EpsdHistory { spring: spring(rng) },
            j: EpsdHistory { spring: spring(rng) },
        });
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_with_models_a_b_d() {
        every_mix::<TypeA>(&hertz(&friction_specs(RollingSpec::A)), |_| ());
        every_mix::<TypeB>(&hertz(&friction_specs(RollingSpec::B)), |_| ());
        every_mix::<TypeD>(&hertz(&friction_specs(RollingSpec::D)), |_| ());
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_with_models_e_f() {
        let fresh = |rng: &mut Rng| SliderHistory { spring: spring(rng) * 1e-2 };
        every_mix::<TypeE>(&hertz(&slider_specs(RollingSpec::E)), fresh);
        every_mix::<TypeF>(&hertz(&slider_specs(RollingSpec::F)), fresh);
    }

    #[test]
    fn lanes_give_the_bits_of_one_pair_at_a_time_with_the_linear_law() {
        let c = epsd_specs(RollingSpec::CModified)[5];
        let hooke = [HookeStiffness::Given(2e3), HookeStiffness::FromImpactVelocity(1.0), HookeStiffness::Given(5e4)];
        let p: Vec<PairParams> = hooke.iter().enumerate().map(|(k, h)| params(c, NormalModel::Hooke(*h), k == 1)).collect();
        every_mix::<TypeCModified>(&p, |rng| EpsdPairHistory { i: EpsdHistory { spring: spring(rng) }, j: EpsdHistory::default() });
    }

    #[test]
    fn adhesive_pairs_are_not_put_side_by_side() {
        let c = epsd_specs(RollingSpec::CModified)[5];
        let dry = params(c, HERTZ, false);
        for coh in [Cohesion::Sjkr { energy_density: 3e4 }, Cohesion::Sjkr2 { energy_density: 3e4 }, Cohesion::Jkr { work: 0.1 }] {
            let wet = PairParams { cohesion: coh, ..dry };
            assert!(lane_coefs::<F<2>, TypeCModified>(&Coef::new([&wet, &wet])).is_none(), "{coh:?}");
            assert!(lane_coefs::<F<2>, TypeCModified>(&Coef::new([&dry, &wet])).is_none(), "{coh:?} beside none");
        }
        assert!(lane_coefs::<F<2>, TypeCModified>(&Coef::new([&dry, &dry])).is_some());
    }

    #[test]
    fn pairs_of_two_normal_laws_or_two_rolling_models_are_not_put_side_by_side() {
        let c = epsd_specs(RollingSpec::C)[1];
        let (a, b) = (params(c, HERTZ, false), params(c, NormalModel::Hooke(HookeStiffness::Given(1e3)), false));
        assert!(lane_coefs::<F<2>, TypeC>(&Coef::new([&a, &b])).is_none(), "Hertz beside Hooke");
        let d = params(friction_specs(RollingSpec::D)[0], HERTZ, false);
        assert!(lane_coefs::<F<2>, TypeC>(&Coef::new([&a, &d])).is_none(), "C beside D");
        assert!(lane_coefs::<F<2>, TypeC>(&Coef::new([&a, &a])).is_some());
    }
}
