//! Particle-pair contacts evaluated side by side, one per lane of a vector register: two in
//! an SSE2 register, four in an AVX one.
//!
//! A contact's time is its chain of dependent operations (the distance, √(R*δ), √(S_n m*), the
//! Coulomb and rolling caps), and consecutive contacts do not overlap in the processor: making
//! each contact wait on the previous one's torques costs nothing measurable. Independent
//! contacts in the lanes of one instruction wait once for all; the wider the register, the
//! fewer instructions a contact takes.
//!
//! Every lane does exactly the operations of the one-contact path ([`super::resolve_detailed`]
//! with the Hertz law, [`super::tangential::mindlin`], the rolling model's lane form), in the
//! same order, and IEEE arithmetic rounds each the same in a lane as alone: the lanes give the
//! same bits as the contacts one by one (tested below for two and four lanes), so which
//! contacts share a register (it depends on how the list is cut into pieces and on the
//! processor's register width) changes nothing. Branches become selects; the root of a rare
//! branch (a sliding contact, a turned spring) is taken only if a lane needs it.
//!
//! The lane count is the const parameter `N` of [`F`], [`M`] and [`V`]; [`W<N>`] implements
//! the operations ([`Simd`]). SSE2 is part of every x86-64 processor, so two lanes need no
//! feature detection; four lanes use AVX, and the force loop runs them only in its copy
//! compiled for AVX, on a processor that has it. Other targets get the same operations on
//! arrays. Models without a lane form, the linear normal law and the energy ledger use the
//! one-contact path.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::rolling::RollingModel;
use super::tangential::mindlin::TangentialHistory;
use super::{NormalModel, PairParams};
use crate::math::Vec3;

/// The lane operations for `N` lanes.
pub struct W<const N: usize>;

/// The operations on `N` lanes of `f64` (or of masks: all bits set or clear).
pub trait Simd<const N: usize> {
    /// The register.
    type Reg: Copy;
    /// Lane by lane `a + b`.
    fn add(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Lane by lane `a − b`.
    fn sub(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Lane by lane `a · b`.
    fn mul(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Lane by lane `a / b`.
    fn div(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Mask of `a < b`.
    fn lt(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Mask of `a > b`.
    fn gt(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Mask of `a >= b`.
    fn ge(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Mask of `a == b`.
    fn eq(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Bits of `a & b`.
    fn and(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Bits of `!a & b`.
    fn andnot(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Bits of `a | b`.
    fn or(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Bits of `a ^ b`.
    fn xor(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// `a` where `a > b`, else `b` (as `maxpd`).
    fn max(a: Self::Reg, b: Self::Reg) -> Self::Reg;
    /// Lane by lane √a.
    fn sqrt(a: Self::Reg) -> Self::Reg;
    /// `v` in every lane.
    fn splat(v: f64) -> Self::Reg;
    /// Lane `l` is `v[l]`.
    fn set(v: [f64; N]) -> Self::Reg;
    /// The lanes.
    fn lanes(a: Self::Reg) -> [f64; N];
    /// Whether some lane of a mask is set.
    fn any(m: Self::Reg) -> bool;
    /// Every bit set.
    fn all_set() -> Self::Reg;
    /// x, y and z of the 3-vectors at `p`, straight from memory into registers (no round trip
    /// through the stack).
    fn gather3(p: [&[f64; 3]; N]) -> [Self::Reg; 3];
    /// The inverse of [`Simd::gather3`].
    fn scatter3(v: [Self::Reg; 3], p: [&mut [f64; 3]; N]);
}

/// The x86-64 registers: SSE2 for two lanes, AVX for four.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{Simd, W};
    use std::arch::x86_64::*;

    /// A method `$name` of two registers that is the intrinsic `$intr`.
    macro_rules! op2 {
        ($name:ident, $intr:ident) => {
            #[inline(always)]
            fn $name(a: Self::Reg, b: Self::Reg) -> Self::Reg {
                // SAFETY: see the impl's note.
                unsafe { $intr(a, b) }
            }
        };
    }
    /// A comparison `$name` that is `_mm256_cmp_pd` with predicate `$pred`.
    macro_rules! cmp4 {
        ($name:ident, $pred:ident) => {
            #[inline(always)]
            fn $name(a: __m256d, b: __m256d) -> __m256d {
                // SAFETY: see the impl's note.
                unsafe { _mm256_cmp_pd::<$pred>(a, b) }
            }
        };
    }

    // SAFETY (every method): SSE2 is part of the x86-64 baseline, so these intrinsics are always
    // available; they read and write only their arguments and the 3-vectors they are given.
    impl Simd<2> for W<2> {
        type Reg = __m128d;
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
        fn sqrt(a: __m128d) -> __m128d {
            unsafe { _mm_sqrt_pd(a) }
        }
        #[inline(always)]
        fn splat(v: f64) -> __m128d {
            unsafe { _mm_set1_pd(v) }
        }
        #[inline(always)]
        fn set(v: [f64; 2]) -> __m128d {
            unsafe { _mm_set_pd(v[1], v[0]) }
        }
        #[inline(always)]
        fn lanes(a: __m128d) -> [f64; 2] {
            // SAFETY: the register is two f64s.
            unsafe { std::mem::transmute::<__m128d, [f64; 2]>(a) }
        }
        #[inline(always)]
        fn any(m: __m128d) -> bool {
            unsafe { _mm_movemask_pd(m) != 0 }
        }
        #[inline(always)]
        fn all_set() -> __m128d {
            unsafe { _mm_castsi128_pd(_mm_set1_epi64x(-1)) }
        }
        /// Two 16-byte loads, two 8-byte loads and two shuffles.
        #[inline(always)]
        fn gather3([a, b]: [&[f64; 3]; 2]) -> [__m128d; 3] {
            unsafe {
                let (pa, pb) = (a.as_ptr(), b.as_ptr());
                let (xya, xyb) = (_mm_loadu_pd(pa), _mm_loadu_pd(pb));
                [_mm_unpacklo_pd(xya, xyb), _mm_unpackhi_pd(xya, xyb), _mm_loadh_pd(_mm_load_sd(pa.add(2)), pb.add(2))]
            }
        }
        #[inline(always)]
        fn scatter3(v: [__m128d; 3], [a, b]: [&mut [f64; 3]; 2]) {
            unsafe {
                let (pa, pb) = (a.as_mut_ptr(), b.as_mut_ptr());
                _mm_storeu_pd(pa, _mm_unpacklo_pd(v[0], v[1]));
                _mm_storeu_pd(pb, _mm_unpackhi_pd(v[0], v[1]));
                _mm_store_sd(pa.add(2), v[2]);
                _mm_storeh_pd(pb.add(2), v[2]);
            }
        }
    }

    // SAFETY (every method): the processor has AVX. The force loop calls the four-lane path only
    // from its copy compiled for AVX, which it runs only where `is_x86_feature_detected!("avx")`
    // (and the tests only after the same check). The intrinsics read and write only their
    // arguments and the 3-vectors they are given.
    //
    // The comparisons use the predicates of SSE2's `cmpltpd` family (ordered, signalling; `gt`
    // and `ge` are `lt` and `le` with the operands swapped), so a NaN lane gives the same mask.
    impl Simd<4> for W<4> {
        type Reg = __m256d;
        op2!(add, _mm256_add_pd);
        op2!(sub, _mm256_sub_pd);
        op2!(mul, _mm256_mul_pd);
        op2!(div, _mm256_div_pd);
        cmp4!(lt, _CMP_LT_OS);
        cmp4!(gt, _CMP_GT_OS);
        cmp4!(ge, _CMP_GE_OS);
        cmp4!(eq, _CMP_EQ_OQ);
        op2!(and, _mm256_and_pd);
        op2!(andnot, _mm256_andnot_pd);
        op2!(or, _mm256_or_pd);
        op2!(xor, _mm256_xor_pd);
        op2!(max, _mm256_max_pd);
        #[inline(always)]
        fn sqrt(a: __m256d) -> __m256d {
            unsafe { _mm256_sqrt_pd(a) }
        }
        #[inline(always)]
        fn splat(v: f64) -> __m256d {
            unsafe { _mm256_set1_pd(v) }
        }
        #[inline(always)]
        fn set(v: [f64; 4]) -> __m256d {
            unsafe { _mm256_set_pd(v[3], v[2], v[1], v[0]) }
        }
        #[inline(always)]
        fn lanes(a: __m256d) -> [f64; 4] {
            // SAFETY: the register is four f64s (a bit cast: no call, where the store intrinsic
            // would stay one outside a function compiled for AVX).
            unsafe { std::mem::transmute::<__m256d, [f64; 4]>(a) }
        }
        #[inline(always)]
        fn any(m: __m256d) -> bool {
            unsafe { _mm256_movemask_pd(m) != 0 }
        }
        #[inline(always)]
        fn all_set() -> __m256d {
            unsafe { _mm256_castsi256_pd(_mm256_set1_epi64x(-1)) }
        }
        /// x and y: (x0 y0 | x2 y2) and (x1 y1 | x3 y3) from four 16-byte loads, then two
        /// unpacks; z from four 8-byte loads into two halves.
        #[inline(always)]
        fn gather3([a, b, c, d]: [&[f64; 3]; 4]) -> [__m256d; 3] {
            unsafe {
                let (pa, pb, pc, pd) = (a.as_ptr(), b.as_ptr(), c.as_ptr(), d.as_ptr());
                let ac = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(pa)), _mm_loadu_pd(pc));
                let bd = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(pb)), _mm_loadu_pd(pd));
                let zab = _mm_loadh_pd(_mm_load_sd(pa.add(2)), pb.add(2));
                let zcd = _mm_loadh_pd(_mm_load_sd(pc.add(2)), pd.add(2));
                [_mm256_unpacklo_pd(ac, bd), _mm256_unpackhi_pd(ac, bd), _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(zab), zcd)]
            }
        }
        #[inline(always)]
        fn scatter3(v: [__m256d; 3], [a, b, c, d]: [&mut [f64; 3]; 4]) {
            unsafe {
                let (pa, pb, pc, pd) = (a.as_mut_ptr(), b.as_mut_ptr(), c.as_mut_ptr(), d.as_mut_ptr());
                let ac = _mm256_unpacklo_pd(v[0], v[1]);
                let bd = _mm256_unpackhi_pd(v[0], v[1]);
                _mm_storeu_pd(pa, _mm256_castpd256_pd128(ac));
                _mm_storeu_pd(pc, _mm256_extractf128_pd::<1>(ac));
                _mm_storeu_pd(pb, _mm256_castpd256_pd128(bd));
                _mm_storeu_pd(pd, _mm256_extractf128_pd::<1>(bd));
                let (zab, zcd) = (_mm256_castpd256_pd128(v[2]), _mm256_extractf128_pd::<1>(v[2]));
                _mm_store_sd(pa.add(2), zab);
                _mm_storeh_pd(pb.add(2), zab);
                _mm_store_sd(pc.add(2), zcd);
                _mm_storeh_pd(pd.add(2), zcd);
            }
        }
    }
}

/// Other targets: the lanes as arrays (the same operations, one lane at a time).
#[cfg(not(target_arch = "x86_64"))]
mod portable {
    use super::{Simd, W};
    const ONES: f64 = f64::from_bits(u64::MAX);
    #[inline(always)]
    fn zip<const N: usize>(a: [f64; N], b: [f64; N], f: impl Fn(f64, f64) -> f64) -> [f64; N] {
        std::array::from_fn(|l| f(a[l], b[l]))
    }
    #[inline(always)]
    fn mask(c: bool) -> f64 {
        if c {
            ONES
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn bits<const N: usize>(a: [f64; N], b: [f64; N], f: impl Fn(u64, u64) -> u64) -> [f64; N] {
        zip(a, b, |x, y| f64::from_bits(f(x.to_bits(), y.to_bits())))
    }
    impl<const N: usize> Simd<N> for W<N> {
        type Reg = [f64; N];
        fn add(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| x + y)
        }
        fn sub(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| x - y)
        }
        fn mul(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| x * y)
        }
        fn div(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| x / y)
        }
        fn lt(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| mask(x < y))
        }
        fn gt(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| mask(x > y))
        }
        fn ge(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| mask(x >= y))
        }
        fn eq(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| mask(x == y))
        }
        fn and(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            bits(a, b, |x, y| x & y)
        }
        fn andnot(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            bits(a, b, |x, y| !x & y)
        }
        fn or(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            bits(a, b, |x, y| x | y)
        }
        fn xor(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            bits(a, b, |x, y| x ^ y)
        }
        fn max(a: Self::Reg, b: Self::Reg) -> Self::Reg {
            zip(a, b, |x, y| if x > y { x } else { y })
        }
        fn sqrt(a: Self::Reg) -> Self::Reg {
            a.map(f64::sqrt)
        }
        fn splat(v: f64) -> Self::Reg {
            [v; N]
        }
        fn set(v: [f64; N]) -> Self::Reg {
            v
        }
        fn lanes(a: Self::Reg) -> [f64; N] {
            a
        }
        fn any(m: Self::Reg) -> bool {
            m.iter().any(|x| x.to_bits() != 0)
        }
        fn all_set() -> Self::Reg {
            [ONES; N]
        }
        fn gather3(p: [&[f64; 3]; N]) -> [Self::Reg; 3] {
            std::array::from_fn(|k| std::array::from_fn(|l| p[l][k]))
        }
        fn scatter3(v: [Self::Reg; 3], p: [&mut [f64; 3]; N]) {
            for (l, q) in p.into_iter().enumerate() {
                *q = [v[0][l], v[1][l], v[2][l]];
            }
        }
    }
}

/// `N` `f64`, one per contact.
pub struct F<const N: usize>(<W<N> as Simd<N>>::Reg)
where
    W<N>: Simd<N>;

/// `N` lane masks (all bits set or clear), one per contact.
pub struct M<const N: usize>(<W<N> as Simd<N>>::Reg)
where
    W<N>: Simd<N>;

impl<const N: usize> Clone for F<N>
where
    W<N>: Simd<N>,
{
    #[inline(always)]
    fn clone(&self) -> Self {
        *self
    }
}
impl<const N: usize> Copy for F<N> where W<N>: Simd<N> {}
impl<const N: usize> Clone for M<N>
where
    W<N>: Simd<N>,
{
    #[inline(always)]
    fn clone(&self) -> Self {
        *self
    }
}
impl<const N: usize> Copy for M<N> where W<N>: Simd<N> {}

impl<const N: usize> std::fmt::Debug for F<N>
where
    W<N>: Simd<N>,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "F{N}({:?})", W::<N>::lanes(self.0))
    }
}

macro_rules! f_op {
    ($Trait:ident, $method:ident) => {
        impl<const N: usize> $Trait for F<N>
        where
            W<N>: Simd<N>,
        {
            type Output = F<N>;
            #[inline(always)]
            fn $method(self, o: F<N>) -> F<N> {
                F(W::<N>::$method(self.0, o.0))
            }
        }
    };
}
f_op!(Add, add);
f_op!(Sub, sub);
f_op!(Mul, mul);
f_op!(Div, div);

impl<const N: usize> Neg for F<N>
where
    W<N>: Simd<N>,
{
    type Output = F<N>;
    /// The sign bit flipped, as `-x` does.
    #[inline(always)]
    fn neg(self) -> F<N> {
        F(W::<N>::xor(self.0, W::<N>::splat(-0.0)))
    }
}

/// A comparison of each lane of `self` with `o`'s, as a mask.
macro_rules! f_cmp {
    ($name:ident, $op:literal) => {
        #[doc = concat!("Lanes where `self ", $op, " o`.")]
        #[inline(always)]
        pub fn $name(self, o: F<N>) -> M<N> {
            M(W::<N>::$name(self.0, o.0))
        }
    };
}

impl<const N: usize> F<N>
where
    W<N>: Simd<N>,
{
    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(v: f64) -> F<N> {
        F(W::<N>::splat(v))
    }
    /// Lane `l` is `f(l)` (called for lane 0 first).
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> F<N> {
        F(W::<N>::set(std::array::from_fn(f)))
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(self, l: usize) -> f64 {
        W::<N>::lanes(self.0)[l]
    }
    /// √ of each lane.
    #[inline(always)]
    pub fn sqrt(self) -> F<N> {
        F(W::<N>::sqrt(self.0))
    }
    f_cmp!(lt, "<");
    f_cmp!(gt, ">");
    f_cmp!(ge, ">=");
    f_cmp!(eq, "==");
    /// The larger of each lane and `o`'s (`o` where `self` is NaN, as `f64::max` with a number).
    #[inline(always)]
    pub fn max(self, o: F<N>) -> F<N> {
        F(W::<N>::max(self.0, o.0))
    }
}

impl<const N: usize> M<N>
where
    W<N>: Simd<N>,
{
    /// Lane `l` is `f(l)`.
    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> bool) -> M<N> {
        let lane = |b: bool| if b { f64::from_bits(u64::MAX) } else { 0.0 };
        M(W::<N>::set(std::array::from_fn(|l| lane(f(l)))))
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(self, l: usize) -> bool {
        W::<N>::lanes(self.0)[l].to_bits() != 0
    }
    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        W::<N>::any(self.0)
    }
    /// Lanes set in both.
    #[inline(always)]
    pub fn and(self, o: M<N>) -> M<N> {
        M(W::<N>::and(self.0, o.0))
    }
    /// Lanes not set.
    #[inline(always)]
    #[allow(clippy::should_implement_trait)]
    pub fn not(self) -> M<N> {
        M(W::<N>::xor(self.0, W::<N>::all_set()))
    }
    /// `a` where set, `b` elsewhere.
    #[inline(always)]
    pub fn select(self, a: F<N>, b: F<N>) -> F<N> {
        F(W::<N>::or(W::<N>::and(self.0, a.0), W::<N>::andnot(self.0, b.0)))
    }
    /// [`M::select`] of vectors.
    #[inline(always)]
    pub fn select3(self, a: V<N>, b: V<N>) -> V<N> {
        V { x: self.select(a.x, b.x), y: self.select(a.y, b.y), z: self.select(a.z, b.z) }
    }
}

/// `N` 3-vectors, by component.
#[derive(Debug, Clone, Copy)]
pub struct V<const N: usize>
where
    W<N>: Simd<N>,
{
    /// x of each lane.
    pub x: F<N>,
    /// y of each lane.
    pub y: F<N>,
    /// z of each lane.
    pub z: F<N>,
}

impl<const N: usize> V<N>
where
    W<N>: Simd<N>,
{
    /// Zero in every lane.
    #[inline(always)]
    pub fn zeros() -> V<N> {
        V { x: F::splat(0.0), y: F::splat(0.0), z: F::splat(0.0) }
    }
    /// Lane `l` is `f(l)`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> Vec3) -> V<N> {
        let v: [Vec3; N] = std::array::from_fn(f);
        V { x: F::from_fn(|l| v[l].x), y: F::from_fn(|l| v[l].y), z: F::from_fn(|l| v[l].z) }
    }
    /// Lane `l` from `v[l]` (straight into registers).
    #[inline(always)]
    pub fn gather(v: [&Vec3; N]) -> V<N> {
        let [x, y, z] = W::<N>::gather3(std::array::from_fn(|l| &v[l].data.0[0]));
        V { x: F(x), y: F(y), z: F(z) }
    }
    /// Lane `l` into `v[l]`.
    #[inline(always)]
    pub fn store(&self, v: [&mut Vec3; N]) {
        W::<N>::scatter3([self.x.0, self.y.0, self.z.0], v.map(|v| &mut v.data.0[0]));
    }
    /// Lane `l`.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.lane(l), self.y.lane(l), self.z.lane(l))
    }
    /// (x·x + y·y) + z·z, as nalgebra sums.
    #[inline(always)]
    pub fn dot(&self, o: &V<N>) -> F<N> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// |v|², as nalgebra's `norm_squared`.
    #[inline(always)]
    pub fn norm_squared(&self) -> F<N> {
        self.dot(self)
    }
    /// v × o, as nalgebra's `cross`.
    #[inline(always)]
    pub fn cross(&self, o: &V<N>) -> V<N> {
        V { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
    /// Each lane times its scalar.
    #[inline(always)]
    pub fn scale(&self, s: F<N>) -> V<N> {
        V { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    /// Each lane divided by its scalar (component by component, as nalgebra divides).
    #[inline(always)]
    pub fn div(&self, s: F<N>) -> V<N> {
        V { x: self.x / s, y: self.y / s, z: self.z / s }
    }
}

impl<const N: usize> Add for V<N>
where
    W<N>: Simd<N>,
{
    type Output = V<N>;
    #[inline(always)]
    fn add(self, o: V<N>) -> V<N> {
        V { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}

impl<const N: usize> Sub for V<N>
where
    W<N>: Simd<N>,
{
    type Output = V<N>;
    #[inline(always)]
    fn sub(self, o: V<N>) -> V<N> {
        V { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}

impl<const N: usize> Neg for V<N>
where
    W<N>: Simd<N>,
{
    type Output = V<N>;
    #[inline(always)]
    fn neg(self) -> V<N> {
        V { x: -self.x, y: -self.y, z: -self.z }
    }
}

/// [`crate::math::rotate_into_plane`] of each lane: the same series or root, selected per lane
/// (the root only if some lane's history turned by more than the series covers).
#[inline(always)]
pub fn rotate_into_plane<const N: usize>(h: &V<N>, n: &V<N>) -> V<N>
where
    W<N>: Simd<N>,
{
    let len2 = h.norm_squared();
    let hn = h.dot(n);
    let p = *h - n.scale(hn);
    let q = hn * hn / len2;
    let series = F::splat(1.0) + q * (F::splat(0.5) + q * (F::splat(0.375) + q * F::splat(0.3125)));
    let small = q.lt(F::splat(1e-4));
    let mut out = p.scale(series);
    let empty = len2.eq(F::splat(0.0));
    let large = small.not().and(empty.not());
    if large.any() {
        let plen2 = p.norm_squared();
        let root = plen2.gt(F::splat(0.0)).select3(p.scale((len2 / plen2).sqrt()), V::zeros());
        out = large.select3(root, out);
    }
    empty.select3(*h, out)
}

/// What the rolling models' lane forms see of `N` contacts (the fields of
/// [`super::rolling::RollingInput`]).
#[derive(Debug, Clone, Copy)]
pub struct RollingLanes<const N: usize>
where
    W<N>: Simd<N>,
{
    /// Unit normal n.
    pub normal: V<N>,
    /// ω_i, rad/s.
    pub omega_i: V<N>,
    /// ω_j, rad/s.
    pub omega_j: V<N>,
    /// R_i, m.
    pub radius_i: F<N>,
    /// R_j, m.
    pub radius_j: F<N>,
    /// m_i, kg.
    pub mass_i: F<N>,
    /// m_j, kg.
    pub mass_j: F<N>,
    /// I_i, kg·m².
    pub inertia_i: F<N>,
    /// I_j, kg·m².
    pub inertia_j: F<N>,
    /// R*, m.
    pub radius: F<N>,
    /// F_N, N.
    pub normal_load: F<N>,
    /// k_n = F_el/δ, N/m.
    pub normal_stiffness: F<N>,
    /// S_t, N/m.
    pub tangential_stiffness: F<N>,
    /// Time the springs advance by, s.
    pub dt: F<N>,
}

impl<const N: usize> RollingLanes<N>
where
    W<N>: Simd<N>,
{
    /// ω_r: the rolling part of ω_i − ω_j, as [`super::rolling::RollingInput::relative_rolling`].
    #[inline(always)]
    pub fn relative_rolling(&self) -> V<N> {
        let w = self.omega_i - self.omega_j;
        w - self.normal.scale(w.dot(&self.normal))
    }
}

/// `N` particle pairs: positions, velocities and the bodies' constants.
#[derive(Debug, Clone, Copy)]
pub struct PairLanes<const N: usize>
where
    W<N>: Simd<N>,
{
    /// x_i, x_j, m.
    pub position: [V<N>; 2],
    /// |x_i − x_j|, m (the contact test's, so the chain does not start with a root).
    pub dist: F<N>,
    /// v_i, v_j, m/s.
    pub velocity: [V<N>; 2],
    /// ω_i, ω_j, rad/s.
    pub angular_velocity: [V<N>; 2],
    /// R_i, R_j, m.
    pub radius: [F<N>; 2],
    /// m_i, m_j, kg.
    pub mass: [F<N>; 2],
    /// I_i, I_j, kg·m².
    pub inertia: [F<N>; 2],
}

/// What each of the `N` contacts exerts: the force on i (j receives the opposite) and the
/// torques on i and on j.
#[derive(Debug, Clone, Copy)]
pub struct PairLaneForces<const N: usize>
where
    W<N>: Simd<N>,
{
    /// Force on i, N.
    pub force: V<N>,
    /// Torque on i, N·m.
    pub torque_i: V<N>,
    /// Torque on j, N·m.
    pub torque_j: V<N>,
}

/// The parameters of the contacts' material pairs, if every lane has a lane form: the Hertz
/// law and rolling model `R`'s parameters.
#[inline(always)]
pub fn lane_params<R: RollingModel, const N: usize>(p: [&PairParams; N]) -> Option<[&R::Params; N]> {
    if !R::HAS_LANES || p.iter().any(|p| p.normal != NormalModel::Hertz || R::params(&p.rolling).is_none()) {
        return None;
    }
    // (`from_fn`, not `map`: `map` is not always inlined, and this runs per group of lanes.)
    Some(std::array::from_fn(|l| R::params(&p[l].rolling).expect("checked")))
}

/// The one value all lanes point to, if they do (a scene of one material pair): its
/// coefficients are then splat once instead of gathered lane by lane.
#[inline(always)]
pub fn uniform<T, const N: usize>(p: [&T; N]) -> Option<&T> {
    p.iter().all(|q| std::ptr::eq(p[0], *q)).then_some(p[0])
}

/// Field `f` of each lane's `p`.
#[inline(always)]
pub fn gather<T, const N: usize>(p: [&T; N], one: Option<&T>, f: impl Fn(&T) -> f64) -> F<N>
where
    W<N>: Simd<N>,
{
    match one {
        Some(q) => F::splat(f(q)),
        None => F::from_fn(|l| f(p[l])),
    }
}

const SQRT_5_6: f64 = 0.912_870_929_175_276_9;

/// Contacts of `N` touching pairs (id i < id j in each): the lanes form of
/// [`super::resolve_detailed`] with the Hertz law (see the module note). The histories are read
/// from `prev` (the accepted ones) and the updated ones written to `next`. A lane whose spheres
/// do not touch gets no force and fresh histories, as one contact would.
#[inline(always)]
pub fn resolve<R: RollingModel, const N: usize>(
    p: [&PairParams; N],
    rp: [&R::Params; N],
    c: &PairLanes<N>,
    prev: [&(TangentialHistory, R::History); N],
    mut next: [&mut (TangentialHistory, R::History); N],
    dt: f64,
) -> PairLaneForces<N>
where
    W<N>: Simd<N>,
{
    let ([xi, xj], [ri, rj]) = (c.position, c.radius);
    // Geometry (`pair_geometry`).
    let d = xi - xj;
    let dist = c.dist;
    let overlap = ri + rj - dist;
    let touching = overlap.gt(F::splat(0.0)).and(dist.eq(F::splat(0.0)).not());
    let n = d.scale(F::splat(1.0) / dist);
    let point = xi - n.scale(ri - F::splat(0.5) * overlap);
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
    let s_n = F::splat(2.0) * youngs * sqrt_rd;
    let elastic = F::splat(2.0 / 3.0) * s_n * overlap;
    let gamma_n = F::splat(-2.0 * SQRT_5_6) * beta * (s_n * mass).sqrt();
    let s_t = F::splat(8.0) * shear * sqrt_rd;
    let gamma_t = gamma_n * gather(p, one, |q| q.moduli.damping_ratio_t);
    let mut force_n = elastic - gamma_n * vn;
    let clip = M::from_fn(|l| p[l].no_tension).and(force_n.lt(F::splat(0.0)));
    force_n = clip.select(F::splat(0.0), force_n);
    let normal_load = force_n.max(F::splat(0.0));
    // Tangential (Mindlin with the Coulomb slider).
    let spring = V::gather(std::array::from_fn(|l| &prev[l].0.spring));
    let loaded = rotate_into_plane(&spring, &n);
    let mut xi_t = loaded + vt.scale(F::splat(dt));
    let mut ft = -xi_t.scale(s_t) - vt.scale(gamma_t);
    let cap = gather(p, one, |q| q.friction) * normal_load;
    let f2 = ft.norm_squared();
    let slipped = f2.gt(cap * cap);
    if slipped.any() {
        let scaled = ft.scale(f2.gt(F::splat(0.0)).select(cap / f2.sqrt(), F::splat(0.0)));
        let back = s_t.gt(F::splat(0.0)).select3(-(scaled + vt.scale(gamma_t)).div(s_t), V::zeros());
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
        dt: F::splat(dt),
    };
    let mut next_r = next.each_mut().map(|h| &mut h.1);
    let (roll_i, roll_j) = R::torque_lanes(rp, &input, std::array::from_fn(|l| &prev[l].1), &mut next_r);
    let mut out = PairLaneForces { force: n.scale(force_n) + ft, torque_i: lever_i.cross(&ft) + roll_i, torque_j: lever_j.cross(&(-ft)) + roll_j };
    let none = touching.not();
    if none.any() {
        out.force = none.select3(V::zeros(), out.force);
        out.torque_i = none.select3(V::zeros(), out.torque_i);
        out.torque_j = none.select3(V::zeros(), out.torque_j);
        xi_t = none.select3(V::zeros(), xi_t);
        for (l, r) in next_r.iter_mut().enumerate() {
            if none.lane(l) {
                **r = Default::default();
            }
        }
    }
    xi_t.store(next.each_mut().map(|h| &mut h.0.spring));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::rolling::type_c::TypeC;
    use crate::contact::rolling::{Bodies, EpsdHistory, EpsdParams, MuUnit, NoRolling, RollingSpec, RollingStiffness};
    use crate::contact::{resolve_detailed, ContactInput};
    use crate::material::EffectiveModuli;

    /// The one-contact path for a pair (the force loop's `pair`, restated).
    fn one<R: RollingModel, const N: usize>(p: &PairParams, c: &PairLanes<N>, l: usize, t: &mut TangentialHistory, r: &mut R::History, dt: f64) -> [Vec3; 3]
    where
        W<N>: Simd<N>,
    {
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
    fn same_bits<R: RollingModel, const N: usize>(p: [PairParams; N], shared: bool, mut fresh: impl FnMut(&mut Rng) -> R::History)
    where
        R::History: PartialEq + std::fmt::Debug,
        W<N>: Simd<N>,
    {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let p = if shared { [p[0]; N] } else { p };
        let pr: [&PairParams; N] = if shared { [&p[0]; N] } else { std::array::from_fn(|l| &p[l]) };
        assert_eq!(uniform(pr).is_some(), shared);
        let rp = lane_params::<R, N>(pr).expect("lane form");
        for case in 0..400 {
            let r = F::<N>::from_fn(|_| 0.004 + 0.01 * rng.next());
            let rj = F::<N>::from_fn(|_| 0.004 + 0.01 * rng.next());
            let xi = V::<N>::from_fn(|_| rng.v(0.1));
            // Centre distances from 0.9 to 1.02 of the radii's sum: most touch, some do not.
            let dir = V::<N>::from_fn(|_| rng.v(1.0).normalize());
            let gap = F::<N>::from_fn(|_| 0.9 + 0.12 * rng.next());
            let xj = xi - dir.scale((r + rj) * gap);
            let c = PairLanes {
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
                let out = resolve::<R, N>(pr, rp, &c, h.each_ref(), hn.each_mut(), dt);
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

    #[test]
    fn lanes_give_the_bits_of_one_contact_at_a_time_without_rolling() {
        let (p, q) = (params(RollingSpec::None, false), params(RollingSpec::None, true));
        same_bits::<NoRolling, 2>([p, q], false, |_| ());
        same_bits::<NoRolling, 2>([p; 2], true, |_| ());
        if four_lanes() {
            same_bits::<NoRolling, 4>([p, q, q, p], false, |_| ());
            same_bits::<NoRolling, 4>([p; 4], true, |_| ());
        }
    }

    #[test]
    fn lanes_give_the_bits_of_one_contact_at_a_time_with_model_c() {
        let c = |mu_r: f64, eta_r: f64, stiffness, unit| RollingSpec::C(EpsdParams { mu_r, eta_r, j_n: 0.4, stiffness, unit });
        let (r, l) = (MuUnit::PerRadius, MuUnit::Length);
        let p = [
            params(c(0.0007, 0.0, RollingStiffness::Iwashita, l), false),
            params(c(0.05, 0.3, RollingStiffness::Seed, r), false),
            params(c(0.3, 0.3, RollingStiffness::Ai2011, r), true),
            params(c(0.0, 0.0, RollingStiffness::Iwashita, r), false),
            params(c(0.0005, 0.3, RollingStiffness::Ai2011, l), false),
            params(c(0.0007, 0.3, RollingStiffness::Seed, l), true),
        ];
        let fresh = |rng: &mut Rng| EpsdHistory { spring: if rng.next() < 0.3 { Vec3::zeros() } else { rng.v(1e-5) } };
        // Two material pairs side by side (each pair of the six), then one shared pair: the
        // coefficients splat (each stiffness rule, μ_r per radius and as a length). Then four
        // lanes: four pairs in turn side by side, and each shared.
        for a in 0..p.len() {
            for b in 0..p.len() {
                if a != b {
                    same_bits::<TypeC, 2>([p[a], p[b]], false, fresh);
                }
            }
            same_bits::<TypeC, 2>([p[a]; 2], true, fresh);
        }
        if four_lanes() {
            for a in 0..p.len() {
                same_bits::<TypeC, 4>(std::array::from_fn(|l| p[(a + l) % p.len()]), false, fresh);
                same_bits::<TypeC, 4>([p[a]; 4], true, fresh);
            }
        }
    }
}
