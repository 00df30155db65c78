//! The numbers the contact law is written in: one contact (`f64`) or several side by side in
//! the lanes of a vector register ([`crate::contact::lanes::F`]).
//!
//! Every law of [`crate::contact`] (the pair geometry, Hertz and Hooke, Mindlin, the EPSD core
//! and each rolling model) is one function generic over [`Real`], as LAMMPS GRANULAR's
//! stateless kernels serve its host and accelerator code and rapier's constraint solver is
//! generic over `SimdReal`. Instantiated with `f64` it is the one-contact path; with a lane
//! type, `N` contacts at once. Branches are written as masks and selects ([`Real::select`],
//! [`Vector::select`]); a costly branch (a root) is guarded by [`Mask::any`], which for `f64`
//! is the plain `if` of a scalar code. IEEE arithmetic rounds each operation the same in a
//! lane as alone, so the lanes give the bits of the contacts one by one (tested for every
//! model in [`crate::contact::pair`]).

use std::fmt::Debug;
use std::ops::{Add, Div, Index, IndexMut, Mul, Neg, Sub};

use crate::math::Vec3;

/// A truth value per lane.
pub trait Mask: Copy + Debug {
    /// The same value in every lane.
    fn splat(b: bool) -> Self;
    /// Lane `l` is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> bool) -> Self;
    /// Lane `l`.
    fn lane(self, l: usize) -> bool;
    /// Whether some lane is set.
    fn any(self) -> bool;
    /// Lanes set in both.
    fn and(self, o: Self) -> Self;
    /// Lanes not set.
    fn not(self) -> Self;
}

/// One number per lane, with the operations the contact law uses.
pub trait Real: Copy + Debug + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self> {
    /// A mask of the lanes.
    type Mask: Mask;
    /// A 3-vector per lane (nalgebra's [`Vec3`] for `f64`).
    type V: Vector<Self>;
    /// One `X` per lane (`[X; 1]` for `f64`).
    type Arr<X>: Index<usize, Output = X> + IndexMut<usize>;
    /// The number of lanes.
    const LANES: usize;
    /// `v` in every lane.
    fn splat(v: f64) -> Self;
    /// Lane `l` is `f(l)` (called for lane 0 first).
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Lane `l`.
    fn lane(self, l: usize) -> f64;
    /// √ of each lane.
    fn sqrt(self) -> Self;
    /// `self` where `self > o`, else `o` (as `maxpd`; as `f64::max` where `o` is a number).
    fn max(self, o: Self) -> Self;
    /// Each lane to the power `e` (lane by lane: there is no vector `pow`).
    #[inline(always)]
    fn powf(self, e: f64) -> Self {
        Self::from_fn(|l| self.lane(l).powf(e))
    }
    /// Lanes where `self < o`.
    fn lt(self, o: Self) -> Self::Mask;
    /// Lanes where `self > o`.
    fn gt(self, o: Self) -> Self::Mask;
    /// Lanes where `self >= o`.
    fn ge(self, o: Self) -> Self::Mask;
    /// Lanes where `self == o`.
    fn eq(self, o: Self) -> Self::Mask;
    /// `a` where `m` is set, `b` elsewhere.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Lane `l` is `f(l)`.
    fn arr<X>(f: impl FnMut(usize) -> X) -> Self::Arr<X>;
    /// `f` of each lane's `&mut X`, borrowed from `a`.
    fn project<'b, X: 'b, Y: 'b>(a: &'b mut Self::Arr<&mut X>, f: impl Fn(&'b mut X) -> &'b mut Y) -> Self::Arr<&'b mut Y>;
    /// Lane `l` of the result is `*v[l]` (straight from memory into registers).
    fn gather(v: Self::Arr<&Vec3>) -> Self::V;
    /// Lane `l` of `v` into `*out[l]`.
    fn scatter(v: Self::V, out: Self::Arr<&mut Vec3>);
}

/// A 3-vector per lane.
pub trait Vector<T: Real>: Copy + Debug + Add<Output = Self> + Sub<Output = Self> + Neg<Output = Self> {
    /// Zero in every lane.
    fn zeros() -> Self;
    /// Lane `l` is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> Vec3) -> Self;
    /// Lane `l`.
    fn lane(&self, l: usize) -> Vec3;
    /// (x·x + y·y) + z·z, as nalgebra sums.
    fn dot(&self, o: &Self) -> T;
    /// |v|².
    #[inline(always)]
    fn norm_squared(&self) -> T {
        self.dot(self)
    }
    /// v × o.
    fn cross(&self, o: &Self) -> Self;
    /// Each component times `s`.
    fn scale(&self, s: T) -> Self;
    /// Each component divided by `s`.
    fn div(&self, s: T) -> Self;
    /// `a` where `m` is set, `b` elsewhere.
    fn select(m: T::Mask, a: Self, b: Self) -> Self;
}

impl Mask for bool {
    #[inline(always)]
    fn splat(b: bool) -> bool {
        b
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> bool {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn and(self, o: bool) -> bool {
        self & o
    }
    #[inline(always)]
    fn not(self) -> bool {
        !self
    }
}

impl Real for f64 {
    type Mask = bool;
    type V = Vec3;
    type Arr<X> = [X; 1];
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> f64 {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max(self, o: f64) -> f64 {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn powf(self, e: f64) -> f64 {
        f64::powf(self, e)
    }
    #[inline(always)]
    fn lt(self, o: f64) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: f64) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: f64) -> bool {
        self >= o
    }
    #[inline(always)]
    fn eq(self, o: f64) -> bool {
        self == o
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn arr<X>(mut f: impl FnMut(usize) -> X) -> [X; 1] {
        [f(0)]
    }
    #[inline(always)]
    fn project<'b, X: 'b, Y: 'b>([a]: &'b mut [&mut X; 1], f: impl Fn(&'b mut X) -> &'b mut Y) -> [&'b mut Y; 1] {
        [f(a)]
    }
    #[inline(always)]
    fn gather([v]: [&Vec3; 1]) -> Vec3 {
        *v
    }
    #[inline(always)]
    fn scatter(v: Vec3, [out]: [&mut Vec3; 1]) {
        *out = v;
    }
}

impl Vector<f64> for Vec3 {
    #[inline(always)]
    fn zeros() -> Vec3 {
        Vec3::zeros()
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> Vec3) -> Vec3 {
        f(0)
    }
    #[inline(always)]
    fn lane(&self, _: usize) -> Vec3 {
        *self
    }
    #[inline(always)]
    fn dot(&self, o: &Vec3) -> f64 {
        nalgebra::Matrix::dot(self, o)
    }
    #[inline(always)]
    fn norm_squared(&self) -> f64 {
        nalgebra::Matrix::norm_squared(self)
    }
    #[inline(always)]
    fn cross(&self, o: &Vec3) -> Vec3 {
        nalgebra::Matrix::cross(self, o)
    }
    #[inline(always)]
    fn scale(&self, s: f64) -> Vec3 {
        self * s
    }
    #[inline(always)]
    fn div(&self, s: f64) -> Vec3 {
        self / s
    }
    #[inline(always)]
    fn select(m: bool, a: Vec3, b: Vec3) -> Vec3 {
        if m {
            a
        } else {
            b
        }
    }
}

/// The coefficients of each lane's contact (a material pair's, a rolling model's), and the one
/// they all share when they do (a scene of one material pair: its numbers are then splat once
/// instead of gathered lane by lane).
pub struct Coef<'a, T: Real, X> {
    /// Each lane's.
    pub each: T::Arr<&'a X>,
    /// The one all lanes point to, if they do.
    pub one: Option<&'a X>,
}

impl<'a, T: Real, X> Coef<'a, T, X> {
    /// The coefficients of the lanes' contacts.
    #[inline(always)]
    pub fn new(each: T::Arr<&'a X>) -> Self {
        let first = each[0];
        let one = (0..T::LANES).all(|l| std::ptr::eq(first, each[l])).then_some(first);
        Coef { each, one }
    }
    /// Field `f` of each lane's coefficients.
    #[inline(always)]
    pub fn num(&self, f: impl Fn(&X) -> f64) -> T {
        match self.one {
            Some(q) => T::splat(f(q)),
            None => T::from_fn(|l| f(self.each[l])),
        }
    }
    /// Property `f` of each lane's coefficients.
    #[inline(always)]
    pub fn mask(&self, f: impl Fn(&X) -> bool) -> T::Mask {
        match self.one {
            Some(q) => T::Mask::splat(f(q)),
            None => T::Mask::from_fn(|l| f(self.each[l])),
        }
    }
    /// Whether `f` holds for every lane's coefficients.
    #[inline(always)]
    pub fn all(&self, f: impl Fn(&X) -> bool) -> bool {
        match self.one {
            Some(q) => f(q),
            None => (0..T::LANES).all(|l| f(self.each[l])),
        }
    }
    /// The part `f` of each lane's coefficients, if every lane has it.
    #[inline(always)]
    pub fn part<Y>(&self, f: impl Fn(&'a X) -> Option<&'a Y>) -> Option<Coef<'a, T, Y>> {
        if let Some(q) = self.one {
            return f(q).map(|y| Coef { each: T::arr(|_| y), one: Some(y) });
        }
        if !(0..T::LANES).all(|l| f(self.each[l]).is_some()) {
            return None;
        }
        let each = T::arr(|l| f(self.each[l]).expect("checked"));
        Some(Coef::new(each))
    }
}

impl<'a, X> Coef<'a, f64, X> {
    /// The coefficients of one contact.
    #[inline(always)]
    pub fn of(p: &'a X) -> Self {
        Coef { each: [p], one: Some(p) }
    }
}

/// `v` with its component along the unit vector `n` removed.
#[inline(always)]
pub fn tangential_part<T: Real>(v: &T::V, n: &T::V) -> T::V {
    *v - n.scale(v.dot(n))
}

/// |v|.
#[inline(always)]
pub fn norm<T: Real>(v: &T::V) -> T {
    v.norm_squared().sqrt()
}

/// The unit vector of `w`, or zero for a zero vector.
#[inline(always)]
pub fn unit_or_zero<T: Real>(w: &T::V) -> T::V {
    let n = norm::<T>(w);
    T::V::select(n.gt(T::splat(0.0)), w.div(n), T::V::zeros())
}

/// Rotates a history vector into the tangent plane of `n`, keeping its length.
///
/// Contact histories (tangential and rolling springs) live in the tangent plane of the contact.
/// When the contact normal turns, the stored vector is projected onto the new plane and
/// rescaled to its old length, as LIGGGHTS and LAMMPS do.
///
/// The rescaling factor is 1/√(1 − q), q = (h·n)²/|h|² the squared sine of the tilt. From one
/// step to the next the normal turns little (q ~ 1e-8), and there the factor is its series
/// 1 + q/2 + 3q²/8 + 5q³/16, whose error 35q⁴/128 is below 3e-17 for q < 1e-4: the length is
/// kept to rounding without a square root, the slowest step of a contact. Larger tilts take the
/// root (only if some lane needs it).
#[inline(always)]
pub fn rotate_into_plane<T: Real>(h: &T::V, n: &T::V) -> T::V {
    let len2 = h.norm_squared();
    let hn = h.dot(n);
    let p = *h - n.scale(hn);
    let q = hn * hn / len2;
    let series = T::splat(1.0) + q * (T::splat(0.5) + q * (T::splat(0.375) + q * T::splat(0.3125)));
    let small = q.lt(T::splat(1e-4));
    let mut out = p.scale(series);
    let empty = len2.eq(T::splat(0.0));
    let large = small.not().and(empty.not());
    if large.any() {
        let plen2 = p.norm_squared();
        let root = T::V::select(plen2.gt(T::splat(0.0)), p.scale((len2 / plen2).sqrt()), T::V::zeros());
        out = T::V::select(large, root, out);
    }
    T::V::select(empty, *h, out)
}
