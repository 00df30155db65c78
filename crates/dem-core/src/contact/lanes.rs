//! Two particle-pair contacts evaluated side by side, one per lane of an SSE2 register.
//!
//! A contact's time is its chain of dependent operations (the distance, √(R*δ), √(S_n m*), the
//! Coulomb and rolling caps), and consecutive contacts do not overlap in the processor: making
//! each contact wait on the previous one's torques costs nothing measurable. Two independent
//! contacts in the two lanes of one instruction wait once for both.
//!
//! Every lane does exactly the operations of the one-contact path ([`super::resolve_detailed`]
//! with the Hertz law, [`super::tangential::mindlin`], the rolling model's lane form), in the
//! same order, and IEEE arithmetic rounds each the same in a lane as alone: the lanes give the
//! same bits as the contacts one by one (tested below), so which contacts share a register (it
//! depends on how the list is cut into pieces) changes nothing. Branches become selects; the
//! root of a rare branch (a sliding contact, a turned spring) is taken only if a lane needs it.
//!
//! SSE2 is part of every x86-64 processor, so no feature detection is needed; other targets
//! get the same operations on two-element arrays. Models without a lane form, the linear normal
//! law and the energy ledger use the one-contact path.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::rolling::RollingModel;
use super::tangential::mindlin::TangentialHistory;
use super::{NormalModel, PairParams};
use crate::math::Vec3;

/// Number of lanes.
pub(crate) const LANES: usize = 2;

#[cfg(target_arch = "x86_64")]
mod simd {
    //! The lanes as SSE2 registers.
    use std::arch::x86_64::*;

    /// Two `f64`.
    pub type Reg = __m128d;

    // SAFETY (every function here): SSE2 is part of the x86-64 baseline, so these intrinsics
    // are always available; they read and write only their arguments.
    macro_rules! op2 {
        ($name:ident, $intr:ident) => {
            #[inline(always)]
            pub fn $name(a: Reg, b: Reg) -> Reg {
                unsafe { $intr(a, b) }
            }
        };
    }
    op2!(add, _mm_add_pd);
    op2!(sub, _mm_sub_pd);
    op2!(mul, _mm_mul_pd);
    op2!(div, _mm_div_pd);
    op2!(lt, _mm_cmplt_pd);
    op2!(gt, _mm_cmpgt_pd);
    op2!(ge, _mm_cmpge_pd);
    op2!(eq, _mm_cmpeq_pd);
    op2!(and, _mm_and_pd);
    op2!(andnot, _mm_andnot_pd);
    op2!(or, _mm_or_pd);
    op2!(xor, _mm_xor_pd);
    op2!(max, _mm_max_pd);
    #[inline(always)]
    pub fn sqrt(a: Reg) -> Reg {
        unsafe { _mm_sqrt_pd(a) }
    }
    #[inline(always)]
    pub fn splat(v: f64) -> Reg {
        unsafe { _mm_set1_pd(v) }
    }
    #[inline(always)]
    pub fn set(l0: f64, l1: f64) -> Reg {
        unsafe { _mm_set_pd(l1, l0) }
    }
    #[inline(always)]
    pub fn lanes(a: Reg) -> [f64; 2] {
        let mut out = [0.0; 2];
        unsafe { _mm_storeu_pd(out.as_mut_ptr(), a) };
        out
    }
    #[inline(always)]
    pub fn any(m: Reg) -> bool {
        unsafe { _mm_movemask_pd(m) != 0 }
    }
    #[inline(always)]
    pub fn all_set() -> Reg {
        unsafe { _mm_castsi128_pd(_mm_set1_epi64x(-1)) }
    }
    /// x, y and z of the 3-vectors at `a` and `b`, straight from memory into registers (two
    /// 16-byte loads, two 8-byte loads and two shuffles; no round trip through the stack).
    #[inline(always)]
    pub fn gather3(a: &[f64; 3], b: &[f64; 3]) -> [Reg; 3] {
        unsafe {
            let (pa, pb) = (a.as_ptr(), b.as_ptr());
            let (xya, xyb) = (_mm_loadu_pd(pa), _mm_loadu_pd(pb));
            [_mm_unpacklo_pd(xya, xyb), _mm_unpackhi_pd(xya, xyb), _mm_loadh_pd(_mm_load_sd(pa.add(2)), pb.add(2))]
        }
    }
    /// The inverse of [`gather3`].
    #[inline(always)]
    pub fn scatter3(v: [Reg; 3], a: &mut [f64; 3], b: &mut [f64; 3]) {
        unsafe {
            let (pa, pb) = (a.as_mut_ptr(), b.as_mut_ptr());
            _mm_storeu_pd(pa, _mm_unpacklo_pd(v[0], v[1]));
            _mm_storeu_pd(pb, _mm_unpackhi_pd(v[0], v[1]));
            _mm_store_sd(pa.add(2), v[2]);
            _mm_storeh_pd(pb.add(2), v[2]);
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod simd {
    //! The lanes as two-element arrays (the same operations, one lane at a time).
    pub type Reg = [f64; 2];
    const ONES: f64 = f64::from_bits(u64::MAX);
    #[inline(always)]
    fn zip(a: Reg, b: Reg, f: impl Fn(f64, f64) -> f64) -> Reg {
        [f(a[0], b[0]), f(a[1], b[1])]
    }
    #[inline(always)]
    fn mask(c: bool) -> f64 {
        if c { ONES } else { 0.0 }
    }
    #[inline(always)]
    fn bits(a: Reg, b: Reg, f: impl Fn(u64, u64) -> u64) -> Reg {
        zip(a, b, |x, y| f64::from_bits(f(x.to_bits(), y.to_bits())))
    }
    pub fn add(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| x + y) }
    pub fn sub(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| x - y) }
    pub fn mul(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| x * y) }
    pub fn div(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| x / y) }
    pub fn lt(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| mask(x < y)) }
    pub fn gt(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| mask(x > y)) }
    pub fn ge(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| mask(x >= y)) }
    pub fn eq(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| mask(x == y)) }
    pub fn and(a: Reg, b: Reg) -> Reg { bits(a, b, |x, y| x & y) }
    pub fn andnot(a: Reg, b: Reg) -> Reg { bits(a, b, |x, y| !x & y) }
    pub fn or(a: Reg, b: Reg) -> Reg { bits(a, b, |x, y| x | y) }
    pub fn xor(a: Reg, b: Reg) -> Reg { bits(a, b, |x, y| x ^ y) }
    pub fn max(a: Reg, b: Reg) -> Reg { zip(a, b, |x, y| if x > y { x } else { y }) }
    pub fn sqrt(a: Reg) -> Reg { [a[0].sqrt(), a[1].sqrt()] }
    pub fn splat(v: f64) -> Reg { [v, v] }
    pub fn set(l0: f64, l1: f64) -> Reg { [l0, l1] }
    pub fn lanes(a: Reg) -> [f64; 2] { a }
    pub fn any(m: Reg) -> bool { m[0].to_bits() != 0 || m[1].to_bits() != 0 }
    pub fn all_set() -> Reg { [ONES, ONES] }
    pub fn gather3(a: &[f64; 3], b: &[f64; 3]) -> [Reg; 3] { [[a[0], b[0]], [a[1], b[1]], [a[2], b[2]]] }
    pub fn scatter3(v: [Reg; 3], a: &mut [f64; 3], b: &mut [f64; 3]) {
        for k in 0..3 {
            (a[k], b[k]) = (v[k][0], v[k][1]);
        }
    }
}

/// Two `f64`, one per contact.
#[derive(Clone, Copy)]
pub struct F2(simd::Reg);

/// Two lane masks (all bits set or clear), one per contact.
#[derive(Clone, Copy)]
pub struct M2(simd::Reg);

impl std::fmt::Debug for F2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "F2({:?})", simd::lanes(self.0))
    }
}

macro_rules! f2_op {
    ($Trait:ident, $method:ident) => {
        impl $Trait for F2 {
            type Output = F2;
            #[inline(always)]
            fn $method(self, o: F2) -> F2 {
                F2(simd::$method(self.0, o.0))
            }
        }
    };
}
f2_op!(Add, add);
f2_op!(Sub, sub);
f2_op!(Mul, mul);
f2_op!(Div, div);

impl Neg for F2 {
    type Output = F2;
    /// The sign bit flipped, as `-x` does.
    #[inline(always)]
    fn neg(self) -> F2 {
        F2(simd::xor(self.0, simd::splat(-0.0)))
    }
}

/// A comparison of each lane of `self` with `o`'s, as a mask.
macro_rules! f2_cmp {
    ($name:ident, $op:literal) => {
        #[doc = concat!("Lanes where `self ", $op, " o`.")]
        #[inline(always)]
        pub fn $name(self, o: F2) -> M2 {
            M2(simd::$name(self.0, o.0))
        }
    };
}

impl F2 {
    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(v: f64) -> F2 {
        F2(simd::splat(v))
    }
    /// Lane `l` is `f(l)`.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> f64) -> F2 {
        let l0 = f(0);
        F2(simd::set(l0, f(1)))
    }
    /// Lanes 0 and 1.
    #[inline(always)]
    pub fn pair(l0: f64, l1: f64) -> F2 {
        F2(simd::set(l0, l1))
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(self, l: usize) -> f64 {
        simd::lanes(self.0)[l]
    }
    /// √ of each lane.
    #[inline(always)]
    pub fn sqrt(self) -> F2 {
        F2(simd::sqrt(self.0))
    }
    f2_cmp!(lt, "<");
    f2_cmp!(gt, ">");
    f2_cmp!(ge, ">=");
    f2_cmp!(eq, "==");
    /// The larger of each lane and `o`'s (`o` where `self` is NaN, as `f64::max` with a number).
    #[inline(always)]
    pub fn max(self, o: F2) -> F2 {
        F2(simd::max(self.0, o.0))
    }
}

impl M2 {
    /// Lane `l` is `f(l)`.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> bool) -> M2 {
        let l0 = f(0);
        let lane = |b: bool| if b { f64::from_bits(u64::MAX) } else { 0.0 };
        M2(simd::set(lane(l0), lane(f(1))))
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(self, l: usize) -> bool {
        simd::lanes(self.0)[l].to_bits() != 0
    }
    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        simd::any(self.0)
    }
    /// Lanes set in both.
    #[inline(always)]
    pub fn and(self, o: M2) -> M2 {
        M2(simd::and(self.0, o.0))
    }
    /// Lanes not set.
    #[inline(always)]
    #[allow(clippy::should_implement_trait)]
    pub fn not(self) -> M2 {
        M2(simd::xor(self.0, simd::all_set()))
    }
    /// `a` where set, `b` elsewhere.
    #[inline(always)]
    pub fn select(self, a: F2, b: F2) -> F2 {
        F2(simd::or(simd::and(self.0, a.0), simd::andnot(self.0, b.0)))
    }
    /// [`M2::select`] of vectors.
    #[inline(always)]
    pub fn select3(self, a: V2, b: V2) -> V2 {
        V2 { x: self.select(a.x, b.x), y: self.select(a.y, b.y), z: self.select(a.z, b.z) }
    }
}

/// Two 3-vectors, by component.
#[derive(Debug, Clone, Copy)]
pub struct V2 {
    /// x of each lane.
    pub x: F2,
    /// y of each lane.
    pub y: F2,
    /// z of each lane.
    pub z: F2,
}

impl V2 {
    /// Zero in every lane.
    #[inline(always)]
    pub fn zeros() -> V2 {
        V2 { x: F2::splat(0.0), y: F2::splat(0.0), z: F2::splat(0.0) }
    }
    /// Lane `l` is `f(l)`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> Vec3) -> V2 {
        let v: [Vec3; LANES] = std::array::from_fn(f);
        V2 { x: F2::from_fn(|l| v[l].x), y: F2::from_fn(|l| v[l].y), z: F2::from_fn(|l| v[l].z) }
    }
    /// Lanes 0 and 1 from `a` and `b` (straight into registers).
    #[inline(always)]
    pub fn pair(a: &Vec3, b: &Vec3) -> V2 {
        let [x, y, z] = simd::gather3(&a.data.0[0], &b.data.0[0]);
        V2 { x: F2(x), y: F2(y), z: F2(z) }
    }
    /// Lanes 0 and 1 into `a` and `b`.
    #[inline(always)]
    pub fn store(&self, a: &mut Vec3, b: &mut Vec3) {
        simd::scatter3([self.x.0, self.y.0, self.z.0], &mut a.data.0[0], &mut b.data.0[0]);
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.lane(l), self.y.lane(l), self.z.lane(l))
    }
    /// (x·x + y·y) + z·z, as nalgebra sums.
    #[inline(always)]
    pub fn dot(&self, o: &V2) -> F2 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// |v|², as nalgebra's `norm_squared`.
    #[inline(always)]
    pub fn norm_squared(&self) -> F2 {
        self.dot(self)
    }
    /// v × o, as nalgebra's `cross`.
    #[inline(always)]
    pub fn cross(&self, o: &V2) -> V2 {
        V2 { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
    /// Each lane times its scalar.
    #[inline(always)]
    pub fn scale(&self, s: F2) -> V2 {
        V2 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    /// Each lane divided by its scalar (component by component, as nalgebra divides).
    #[inline(always)]
    pub fn div(&self, s: F2) -> V2 {
        V2 { x: self.x / s, y: self.y / s, z: self.z / s }
    }
}

impl Add for V2 {
    type Output = V2;
    #[inline(always)]
    fn add(self, o: V2) -> V2 {
        V2 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}

impl Sub for V2 {
    type Output = V2;
    #[inline(always)]
    fn sub(self, o: V2) -> V2 {
        V2 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}

impl Neg for V2 {
    type Output = V2;
    #[inline(always)]
    fn neg(self) -> V2 {
        V2 { x: -self.x, y: -self.y, z: -self.z }
    }
}

/// [`crate::math::rotate_into_plane`] of each lane: the same series or root, selected per lane
/// (the root only if some lane's history turned by more than the series covers).
#[inline(always)]
pub fn rotate_into_plane(h: &V2, n: &V2) -> V2 {
    let len2 = h.norm_squared();
    let hn = h.dot(n);
    let p = *h - n.scale(hn);
    let q = hn * hn / len2;
    let series = F2::splat(1.0) + q * (F2::splat(0.5) + q * (F2::splat(0.375) + q * F2::splat(0.3125)));
    let small = q.lt(F2::splat(1e-4));
    let mut out = p.scale(series);
    let empty = len2.eq(F2::splat(0.0));
    let large = small.not().and(empty.not());
    if large.any() {
        let plen2 = p.norm_squared();
        let root = plen2.gt(F2::splat(0.0)).select3(p.scale((len2 / plen2).sqrt()), V2::zeros());
        out = large.select3(root, out);
    }
    empty.select3(*h, out)
}

/// What the rolling models' lane forms see of two contacts (the fields of
/// [`super::rolling::RollingInput`]).
#[derive(Debug, Clone, Copy)]
pub struct RollingLanes {
    /// Unit normal n.
    pub normal: V2,
    /// ω_i, rad/s.
    pub omega_i: V2,
    /// ω_j, rad/s.
    pub omega_j: V2,
    /// R_i, m.
    pub radius_i: F2,
    /// R_j, m.
    pub radius_j: F2,
    /// m_i, kg.
    pub mass_i: F2,
    /// m_j, kg.
    pub mass_j: F2,
    /// I_i, kg·m².
    pub inertia_i: F2,
    /// I_j, kg·m².
    pub inertia_j: F2,
    /// R*, m.
    pub radius: F2,
    /// F_N, N.
    pub normal_load: F2,
    /// k_n = F_el/δ, N/m.
    pub normal_stiffness: F2,
    /// S_t, N/m.
    pub tangential_stiffness: F2,
    /// Time the springs advance by, s.
    pub dt: F2,
}

impl RollingLanes {
    /// ω_r: the rolling part of ω_i − ω_j, as [`super::rolling::RollingInput::relative_rolling`].
    #[inline(always)]
    pub fn relative_rolling(&self) -> V2 {
        let w = self.omega_i - self.omega_j;
        w - self.normal.scale(w.dot(&self.normal))
    }
}

/// Two particle pairs: positions, velocities and the bodies' constants.
#[derive(Debug, Clone, Copy)]
pub struct PairLanes {
    /// x_i, x_j, m.
    pub position: [V2; 2],
    /// |x_i − x_j|, m (the contact test's, so the chain does not start with a root).
    pub dist: F2,
    /// v_i, v_j, m/s.
    pub velocity: [V2; 2],
    /// ω_i, ω_j, rad/s.
    pub angular_velocity: [V2; 2],
    /// R_i, R_j, m.
    pub radius: [F2; 2],
    /// m_i, m_j, kg.
    pub mass: [F2; 2],
    /// I_i, I_j, kg·m².
    pub inertia: [F2; 2],
}

/// What each of the two contacts exerts: the force on i (j receives the opposite) and the
/// torques on i and on j.
#[derive(Debug, Clone, Copy)]
pub struct PairLaneForces {
    /// Force on i, N.
    pub force: V2,
    /// Torque on i, N·m.
    pub torque_i: V2,
    /// Torque on j, N·m.
    pub torque_j: V2,
}

/// The parameters of the two contacts' material pairs, if every lane has a lane form: the
/// Hertz law and rolling model `R`'s parameters.
#[inline(always)]
pub fn lane_params<R: RollingModel>(p: [&PairParams; LANES]) -> Option<[&R::Params; LANES]> {
    if p.iter().any(|p| p.normal != NormalModel::Hertz) || !R::HAS_LANES {
        return None;
    }
    let rp = p.map(|p| R::params(&p.rolling));
    if rp.iter().any(|r| r.is_none()) {
        return None;
    }
    Some(rp.map(|r| r.expect("checked")))
}

/// The one value all lanes point to, if they do (a scene of one material pair): its
/// coefficients are then splat once instead of gathered lane by lane.
#[inline(always)]
pub fn uniform<T>(p: [&T; LANES]) -> Option<&T> {
    p.iter().all(|q| std::ptr::eq(p[0], *q)).then_some(p[0])
}

/// Field `f` of each lane's `p`.
#[inline(always)]
pub fn gather<T>(p: [&T; LANES], one: Option<&T>, f: impl Fn(&T) -> f64) -> F2 {
    match one {
        Some(q) => F2::splat(f(q)),
        None => F2::from_fn(|l| f(p[l])),
    }
}

const SQRT_5_6: f64 = 0.912_870_929_175_276_9;

/// Contacts of two touching pairs (id i < id j in each): the lanes form of
/// [`super::resolve_detailed`] with the Hertz law (see the module note). The springs are read
/// from `prev_*` (the accepted histories) and the updated ones written to `next_*`. A lane whose
/// spheres do not touch gets no force and fresh histories, as one contact would.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn resolve2<R: RollingModel>(
    p: [&PairParams; LANES],
    rp: [&R::Params; LANES],
    c: &PairLanes,
    [prev_t0, prev_t1]: [&TangentialHistory; LANES],
    [next_t0, next_t1]: [&mut TangentialHistory; LANES],
    prev_r: [&R::History; LANES],
    next_r: [&mut R::History; LANES],
    dt: f64,
) -> PairLaneForces {
    let ([xi, xj], [ri, rj]) = (c.position, c.radius);
    // Geometry (`pair_geometry`).
    let d = xi - xj;
    let dist = c.dist;
    let overlap = ri + rj - dist;
    let touching = overlap.gt(F2::splat(0.0)).and(dist.eq(F2::splat(0.0)).not());
    let n = d.scale(F2::splat(1.0) / dist);
    let point = xi - n.scale(ri - F2::splat(0.5) * overlap);
    let lever_i = point - xi;
    let lever_j = point - xj;
    let ([vi, vj], [wi, wj]) = (c.velocity, c.angular_velocity);
    let velocity = (vi + wi.cross(&lever_i)) - (vj + wj.cross(&lever_j));
    let [mi, mj] = c.mass;
    let radius = ri * rj / (ri + rj);
    let mass = mi * mj / (mi + mj);
    // Normal (Hertz).
    let vn = velocity.dot(&n);
    let vt = velocity - n.scale(vn);
    let one = uniform(p);
    let youngs = gather(p, one, |q| q.moduli.youngs);
    let shear = gather(p, one, |q| q.moduli.shear);
    let beta = gather(p, one, |q| q.beta);
    let sqrt_rd = (radius * overlap).sqrt();
    let s_n = F2::splat(2.0) * youngs * sqrt_rd;
    let elastic = F2::splat(2.0 / 3.0) * s_n * overlap;
    let gamma_n = F2::splat(-2.0 * SQRT_5_6) * beta * (s_n * mass).sqrt();
    let s_t = F2::splat(8.0) * shear * sqrt_rd;
    let gamma_t = gamma_n * gather(p, one, |q| q.moduli.damping_ratio_t);
    let mut force_n = elastic - gamma_n * vn;
    let clip = M2::from_fn(|l| p[l].no_tension).and(force_n.lt(F2::splat(0.0)));
    force_n = clip.select(F2::splat(0.0), force_n);
    let normal_load = force_n.max(F2::splat(0.0));
    // Tangential (Mindlin with the Coulomb slider).
    let spring = V2::pair(&prev_t0.spring, &prev_t1.spring);
    let loaded = rotate_into_plane(&spring, &n);
    let mut xi_t = loaded + vt.scale(F2::splat(dt));
    let mut ft = -xi_t.scale(s_t) - vt.scale(gamma_t);
    let cap = gather(p, one, |q| q.friction) * normal_load;
    let f2 = ft.norm_squared();
    let slipped = f2.gt(cap * cap);
    if slipped.any() {
        let scaled = ft.scale(f2.gt(F2::splat(0.0)).select(cap / f2.sqrt(), F2::splat(0.0)));
        let back = s_t.gt(F2::splat(0.0)).select3(-(scaled + vt.scale(gamma_t)).div(s_t), V2::zeros());
        ft = slipped.select3(scaled, ft);
        xi_t = slipped.select3(back, xi_t);
    }
    // Rolling.
    let input = RollingLanes {
        normal: n,
        omega_i: wi,
        omega_j: wj,
        radius_i: ri,
        radius_j: rj,
        mass_i: mi,
        mass_j: mj,
        inertia_i: c.inertia[0],
        inertia_j: c.inertia[1],
        radius,
        normal_load,
        normal_stiffness: elastic / overlap,
        tangential_stiffness: s_t,
        dt: F2::splat(dt),
    };
    let mut next_r = next_r;
    let (roll_i, roll_j) = R::torque_lanes(rp, &input, prev_r, &mut next_r);
    let mut out = PairLaneForces {
        force: n.scale(force_n) + ft,
        torque_i: lever_i.cross(&ft) + roll_i,
        torque_j: lever_j.cross(&(-ft)) + roll_j,
    };
    let none = touching.not();
    if none.any() {
        out.force = none.select3(V2::zeros(), out.force);
        out.torque_i = none.select3(V2::zeros(), out.torque_i);
        out.torque_j = none.select3(V2::zeros(), out.torque_j);
        xi_t = none.select3(V2::zeros(), xi_t);
        for (l, r) in next_r.iter_mut().enumerate() {
            if none.lane(l) {
                **r = Default::default();
            }
        }
    }
    xi_t.store(&mut next_t0.spring, &mut next_t1.spring);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::rolling::type_c::TypeC;
    use crate::contact::rolling::{Bodies, EpsdHistory, EpsdParams, NoRolling, RollingSpec, RollingStiffness};
    use crate::contact::{resolve_detailed, ContactInput};
    use crate::material::EffectiveModuli;

    /// The one-contact path for a pair (the force loop's `pair`, restated).
    fn one<R: RollingModel>(p: &PairParams, c: &PairLanes, l: usize, t: &mut TangentialHistory, r: &mut R::History, dt: f64) -> [Vec3; 3] {
        let (xi, xj) = (c.position[0].lane(l), c.position[1].lane(l));
        let (ri, rj) = (c.radius[0].lane(l), c.radius[1].lane(l));
        let d = xi - xj;
        let dist = d.norm();
        let overlap = ri + rj - dist;
        if overlap <= 0.0 || dist == 0.0 {
            *t = Default::default();
            *r = Default::default();
            return [Vec3::zeros(); 3];
        }
        let n = d * (1.0 / dist);
        let point = xi - n * (ri - 0.5 * overlap);
        let (lever_i, lever_j) = (point - xi, point - xj);
        let (wi, wj) = (c.angular_velocity[0].lane(l), c.angular_velocity[1].lane(l));
        let velocity = (c.velocity[0].lane(l) + wi.cross(&lever_i)) - (c.velocity[1].lane(l) + wj.cross(&lever_j));
        let (mi, mj) = (c.mass[0].lane(l), c.mass[1].lane(l));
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
                inertia_i: c.inertia[0].lane(l),
                inertia_j: c.inertia[1].lane(l),
                wall: false,
            },
        };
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

    fn params(rolling: RollingSpec, no_tension: bool) -> PairParams {
        PairParams {
            moduli: EffectiveModuli::of(&crate::Material::new(7860.0, 5e6, 0.25).unwrap(), &crate::Material::new(7860.0, 5e6, 0.25).unwrap()).unwrap(),
            beta: crate::contact::normal::damping_beta(0.75),
            friction: 0.75,
            normal: NormalModel::Hertz,
            no_tension,
            rolling,
        }
    }

    /// Random pairs (some apart, some sliding, some with tilted or empty springs), many steps:
    /// the lanes give the bits of the contacts one by one.
    /// (`p[0]` in every lane, as one shared reference, when `shared`.)
    fn same_bits<R: RollingModel>(p: [PairParams; LANES], shared: bool, mut fresh: impl FnMut(&mut Rng) -> R::History)
    where
        R::History: PartialEq + std::fmt::Debug,
    {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let p = if shared { [p[0]; LANES] } else { p };
        let pr: [&PairParams; LANES] = if shared { [&p[0]; LANES] } else { std::array::from_fn(|l| &p[l]) };
        assert_eq!(uniform(pr).is_some(), shared);
        let rp = lane_params::<R>(pr).expect("lane form");
        for case in 0..400 {
            let r = F2::from_fn(|_| 0.004 + 0.01 * rng.next());
            let rj = F2::from_fn(|_| 0.004 + 0.01 * rng.next());
            let xi = V2::from_fn(|_| rng.v(0.1));
            // Centre distances from 0.9 to 1.02 of the radii's sum: most touch, some do not.
            let dir = V2::from_fn(|_| rng.v(1.0).normalize());
            let gap = F2::from_fn(|_| 0.9 + 0.12 * rng.next());
            let xj = xi - dir.scale((r + rj) * gap);
            let c = PairLanes {
                position: [xi, xj],
                dist: F2::from_fn(|l| (xi.lane(l) - xj.lane(l)).norm()),
                velocity: [V2::from_fn(|_| rng.v(2.0)), V2::from_fn(|_| rng.v(2.0))],
                angular_velocity: [V2::from_fn(|_| rng.v(100.0)), V2::from_fn(|_| rng.v(100.0))],
                radius: [r, rj],
                mass: [r * r * r * F2::splat(33000.0), rj * rj * rj * F2::splat(33000.0)],
                inertia: [r * r * r * r * r * F2::splat(13000.0), rj * rj * rj * rj * rj * F2::splat(13000.0)],
            };
            let mut t: [TangentialHistory; LANES] = std::array::from_fn(|l| TangentialHistory {
                spring: match (case + l) % 4 {
                    0 => Vec3::zeros(),
                    1 => rng.v(1e-6),
                    2 => rng.v(1e-3),
                    _ => dir.lane(l) * 1e-5 + rng.v(1e-9),
                },
            });
            let mut h: [R::History; LANES] = std::array::from_fn(|_| fresh(&mut rng));
            let (mut t1, mut h1) = (t, h);
            for step in 0..3 {
                let dt = if step == 2 { 0.0 } else { 1e-4 };
                let (mut tn, mut hn) = (t, h);
                let out = {
                    let [t0, t1] = &mut tn;
                    let [h0, h1] = &mut hn;
                    resolve2::<R>(pr, rp, &c, [&t[0], &t[1]], [t0, t1], [&h[0], &h[1]], [h0, h1], dt)
                };
                (t, h) = (tn, hn);
                for l in 0..LANES {
                    let want = one::<R>(&p[l], &c, l, &mut t1[l], &mut h1[l], dt);
                    let got = [out.force.lane(l), out.torque_i.lane(l), out.torque_j.lane(l)];
                    for (g, w) in got.iter().zip(&want) {
                        assert_eq!(g.map(f64::to_bits), w.map(f64::to_bits), "case {case} step {step} lane {l}: {g:?} vs {w:?}");
                    }
                    assert_eq!(t[l].spring.map(f64::to_bits), t1[l].spring.map(f64::to_bits), "case {case} lane {l}: spring");
                    assert_eq!(h[l], h1[l], "case {case} lane {l}: rolling history");
                }
            }
        }
    }

    #[test]
    fn lanes_give_the_bits_of_one_contact_at_a_time_without_rolling() {
        let p = params(RollingSpec::None, false);
        same_bits::<NoRolling>([p, params(RollingSpec::None, true)], false, |_| ());
        same_bits::<NoRolling>([p; LANES], true, |_| ());
    }

    #[test]
    fn lanes_give_the_bits_of_one_contact_at_a_time_with_model_c() {
        let c = |mu_r: f64, eta_r: f64, stiffness| RollingSpec::C(EpsdParams { mu_r, eta_r, j_n: 0.4, stiffness });
        let p = [
            params(c(0.0007, 0.0, RollingStiffness::Iwashita), false),
            params(c(0.05, 0.3, RollingStiffness::Seed), false),
            params(c(0.3, 0.3, RollingStiffness::Ai2011), true),
            params(c(0.0, 0.0, RollingStiffness::Iwashita), false),
        ];
        let fresh = |rng: &mut Rng| EpsdHistory { spring: if rng.next() < 0.3 { Vec3::zeros() } else { rng.v(1e-5) } };
        // Two material pairs side by side (each pair of the four), then one shared pair: the
        // coefficients splat (each stiffness rule).
        for a in 0..p.len() {
            for b in 0..p.len() {
                if a != b {
                    same_bits::<TypeC>([p[a], p[b]], false, fresh);
                }
            }
            same_bits::<TypeC>([p[a]; LANES], true, fresh);
        }
    }
}
