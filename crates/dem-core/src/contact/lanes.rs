//! Contacts evaluated side by side, one per lane of a vector register: two in an SSE2
//! register, four in an AVX one. This file is the register type only: [`F`], [`M`] and [`V`]
//! implement [`Real`], [`Mask`] and [`Vector`], and the contact law, written once against
//! those traits ([`crate::real`]), runs in them unchanged.
//!
//! A contact's time is its chain of dependent operations (the distance, √(R*δ), √(S_n m*), the
//! Coulomb and rolling caps), and consecutive contacts do not overlap in the processor.
//! Independent contacts in the lanes of one instruction wait once for all; the wider the
//! register, the fewer instructions a contact takes.
//!
//! IEEE arithmetic rounds each operation the same in a lane as alone: the lanes give the same
//! bits as the contacts one by one (tested in [`super::pair`] for every model, on two and four
//! lanes), so which contacts share a register (it depends on how the list is cut into pieces
//! and on the processor's register width) changes nothing.
//!
//! The lane count is the const parameter `N` of [`F`], [`M`] and [`V`]; [`W<N>`] implements
//! the operations ([`Simd`]). SSE2 is part of every x86-64 processor, so two lanes need no
//! feature detection; four lanes use AVX, and the force loop runs them only in its copy
//! compiled for AVX, on a processor that has it. Other targets get the same operations on
//! arrays.

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::math::Vec3;
use crate::real::{Mask, Real, Vector};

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

impl<const N: usize> std::fmt::Debug for M<N>
where
    W<N>: Simd<N>,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "M{N}({:?})", std::array::from_fn::<bool, N, _>(|l| self.lane(l)))
    }
}

/// A comparison of each lane of `self` with `o`'s, as a mask.
macro_rules! f_cmp {
    ($name:ident) => {
        #[inline(always)]
        fn $name(self, o: F<N>) -> M<N> {
            M(W::<N>::$name(self.0, o.0))
        }
    };
}

impl<const N: usize> Real for F<N>
where
    W<N>: Simd<N>,
{
    type Mask = M<N>;
    type V = V<N>;
    type Arr<X> = [X; N];
    const LANES: usize = N;
    #[inline(always)]
    fn splat(v: f64) -> F<N> {
        F(W::<N>::splat(v))
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> F<N> {
        F(W::<N>::set(std::array::from_fn(f)))
    }
    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        W::<N>::lanes(self.0)[l]
    }
    #[inline(always)]
    fn sqrt(self) -> F<N> {
        F(W::<N>::sqrt(self.0))
    }
    #[inline(always)]
    fn max(self, o: F<N>) -> F<N> {
        F(W::<N>::max(self.0, o.0))
    }
    f_cmp!(lt);
    f_cmp!(gt);
    f_cmp!(ge);
    f_cmp!(eq);
    #[inline(always)]
    fn select(m: M<N>, a: F<N>, b: F<N>) -> F<N> {
        F(W::<N>::or(W::<N>::and(m.0, a.0), W::<N>::andnot(m.0, b.0)))
    }
    #[inline(always)]
    fn arr<X>(f: impl FnMut(usize) -> X) -> [X; N] {
        std::array::from_fn(f)
    }
    #[inline(always)]
    fn project<'b, X: 'b, Y: 'b>(a: &'b mut [&mut X; N], f: impl Fn(&'b mut X) -> &'b mut Y) -> [&'b mut Y; N] {
        a.each_mut().map(|x| f(&mut **x))
    }
    #[inline(always)]
    fn gather(v: [&Vec3; N]) -> V<N> {
        let [x, y, z] = W::<N>::gather3(std::array::from_fn(|l| &v[l].data.0[0]));
        V { x: F(x), y: F(y), z: F(z) }
    }
    #[inline(always)]
    fn scatter(v: V<N>, out: [&mut Vec3; N]) {
        W::<N>::scatter3([v.x.0, v.y.0, v.z.0], out.map(|v| &mut v.data.0[0]));
    }
}

impl<const N: usize> Mask for M<N>
where
    W<N>: Simd<N>,
{
    #[inline(always)]
    fn splat(b: bool) -> M<N> {
        M(if b { W::<N>::all_set() } else { W::<N>::splat(0.0) })
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> M<N> {
        let lane = |b: bool| if b { f64::from_bits(u64::MAX) } else { 0.0 };
        M(W::<N>::set(std::array::from_fn(|l| lane(f(l)))))
    }
    #[inline(always)]
    fn lane(self, l: usize) -> bool {
        W::<N>::lanes(self.0)[l].to_bits() != 0
    }
    #[inline(always)]
    fn any(self) -> bool {
        W::<N>::any(self.0)
    }
    #[inline(always)]
    fn and(self, o: M<N>) -> M<N> {
        M(W::<N>::and(self.0, o.0))
    }
    #[inline(always)]
    fn not(self) -> M<N> {
        M(W::<N>::xor(self.0, W::<N>::all_set()))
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

impl<const N: usize> Vector<F<N>> for V<N>
where
    W<N>: Simd<N>,
{
    #[inline(always)]
    fn zeros() -> V<N> {
        let z = F::splat(0.0);
        V { x: z, y: z, z }
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> Vec3) -> V<N> {
        let v: [Vec3; N] = std::array::from_fn(f);
        V { x: F::from_fn(|l| v[l].x), y: F::from_fn(|l| v[l].y), z: F::from_fn(|l| v[l].z) }
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> Vec3 {
        Vec3::new(self.x.lane(l), self.y.lane(l), self.z.lane(l))
    }
    #[inline(always)]
    fn dot(&self, o: &V<N>) -> F<N> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    fn cross(&self, o: &V<N>) -> V<N> {
        V { x: self.y * o.z - self.z * o.y, y: self.z * o.x - self.x * o.z, z: self.x * o.y - self.y * o.x }
    }
    #[inline(always)]
    fn scale(&self, s: F<N>) -> V<N> {
        V { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    #[inline(always)]
    fn div(&self, s: F<N>) -> V<N> {
        V { x: self.x / s, y: self.y / s, z: self.z / s }
    }
    #[inline(always)]
    fn select(m: M<N>, a: V<N>, b: V<N>) -> V<N> {
        V { x: F::select(m, a.x, b.x), y: F::select(m, a.y, b.y), z: F::select(m, a.z, b.z) }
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
