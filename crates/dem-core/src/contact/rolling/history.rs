//! The rolling models' per-contact state: the typed histories, the force loop's buffers of
//! them, and how each is loaded into registers for a model's law ([`Springs`]).

use super::type_c_modified;
use super::{EpsdHistory, SliderHistory};
use crate::contact::tangential::mindlin::TangentialHistory;
use crate::real::Real;

/// Per-contact rolling state, one typed variant per family of models.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum RollingHistory {
    /// No state.
    #[default]
    None,
    /// One spring torque (model C).
    Epsd(EpsdHistory),
    /// One spring torque per particle (model C-modified).
    EpsdPair(type_c_modified::EpsdPairHistory),
    /// A rolling displacement (models E and F).
    Slider(SliderHistory),
}

/// The force loop's buffer of particle-pair histories, one typed vector per family of rolling
/// models: a contact carries the tangential spring and only what its model needs (24 B with
/// models none, A, B, D; 48 B with C, E, F; 72 B with C-modified; 80 B for mixed models).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum PairHistories {
    /// Models without rolling history.
    Plain(Vec<(TangentialHistory, ())>),
    /// Model C.
    Epsd(Vec<(TangentialHistory, EpsdHistory)>),
    /// Model C-modified.
    EpsdPair(Vec<(TangentialHistory, type_c_modified::EpsdPairHistory)>),
    /// Models E and F.
    Slider(Vec<(TangentialHistory, SliderHistory)>),
    /// Mixed models.
    Any(Vec<(TangentialHistory, RollingHistory)>),
}

impl Default for PairHistories {
    fn default() -> Self {
        PairHistories::Plain(Vec::new())
    }
}

impl PairHistories {
    /// Number of contacts held.
    pub fn len(&self) -> usize {
        match self {
            PairHistories::Plain(v) => v.len(),
            PairHistories::Epsd(v) => v.len(),
            PairHistories::EpsdPair(v) => v.len(),
            PairHistories::Slider(v) => v.len(),
            PairHistories::Any(v) => v.len(),
        }
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Tangential spring and rolling state of contact `k`.
    pub fn get(&self, k: usize) -> (TangentialHistory, RollingHistory) {
        match self {
            PairHistories::Plain(v) => (v[k].0, RollingHistory::None),
            PairHistories::Epsd(v) => (v[k].0, RollingHistory::Epsd(v[k].1)),
            PairHistories::EpsdPair(v) => (v[k].0, RollingHistory::EpsdPair(v[k].1)),
            PairHistories::Slider(v) => (v[k].0, RollingHistory::Slider(v[k].1)),
            PairHistories::Any(v) => v[k],
        }
    }

    /// Gives back unused capacity.
    pub fn shrink_to_fit(&mut self) {
        match self {
            PairHistories::Plain(v) => v.shrink_to_fit(),
            PairHistories::Epsd(v) => v.shrink_to_fit(),
            PairHistories::EpsdPair(v) => v.shrink_to_fit(),
            PairHistories::Slider(v) => v.shrink_to_fit(),
            PairHistories::Any(v) => v.shrink_to_fit(),
        }
    }

    /// Bytes of the buffer's capacity.
    pub fn bytes(&self) -> usize {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * size_of::<T>()
        }
        match self {
            PairHistories::Plain(v) => b(v),
            PairHistories::Epsd(v) => b(v),
            PairHistories::EpsdPair(v) => b(v),
            PairHistories::Slider(v) => b(v),
            PairHistories::Any(v) => b(v),
        }
    }
}

/// A rolling history that has its own vector in [`PairHistories`].
pub trait Stored: Copy + Default + Send + Sync {
    /// The vector, if `b` holds this type.
    fn get(b: &PairHistories) -> Option<&Vec<(TangentialHistory, Self)>>;
    /// The vector, replacing `b` by an empty one of this type if it holds another.
    fn get_mut(b: &mut PairHistories) -> &mut Vec<(TangentialHistory, Self)>;
}

macro_rules! stored {
    ($t:ty, $variant:ident) => {
        impl Stored for $t {
            #[inline(always)]
            fn get(b: &PairHistories) -> Option<&Vec<(TangentialHistory, Self)>> {
                match b {
                    PairHistories::$variant(v) => Some(v),
                    _ => None,
                }
            }
            #[inline(always)]
            fn get_mut(b: &mut PairHistories) -> &mut Vec<(TangentialHistory, Self)> {
                if !matches!(b, PairHistories::$variant(_)) {
                    *b = PairHistories::$variant(Vec::new());
                }
                match b {
                    PairHistories::$variant(v) => v,
                    _ => unreachable!("just set"),
                }
            }
        }
    };
}

stored!((), Plain);
stored!(EpsdHistory, Epsd);
stored!(type_c_modified::EpsdPairHistory, EpsdPair);
stored!(SliderHistory, Slider);
stored!(RollingHistory, Any);

/// A rolling history in registers: its springs, one per lane, loaded before a model's law
/// and stored after it.
pub trait Springs: Stored {
    /// The springs of each lane.
    type Regs<T: Real>;
    /// Lane `l`'s springs from `*h[l]`.
    fn gather<T: Real>(h: T::Arr<&Self>) -> Self::Regs<T>;
    /// Lane `l`'s springs into `*h[l]`.
    fn scatter<T: Real>(r: Self::Regs<T>, h: &mut T::Arr<&mut Self>);
}

/// The springs of a history that is one vector `spring` (models C, E and F).
macro_rules! one_spring {
    ($($t:ty),*) => {$(
        impl Springs for $t {
            type Regs<T: Real> = T::V;
            #[inline(always)]
            fn gather<T: Real>(h: T::Arr<&$t>) -> T::V {
                T::gather(T::arr(|l| &h[l].spring))
            }
            #[inline(always)]
            fn scatter<T: Real>(r: T::V, h: &mut T::Arr<&mut $t>) {
                T::scatter(r, T::project(h, |h| &mut h.spring));
            }
        }
    )*};
}

one_spring!(EpsdHistory, SliderHistory);

impl Springs for () {
    type Regs<T: Real> = ();
    #[inline(always)]
    fn gather<T: Real>(_: T::Arr<&()>) {}
    #[inline(always)]
    fn scatter<T: Real>(_: (), _: &mut T::Arr<&mut ()>) {}
}

/// The histories of mixed models stay as they are, one per lane (see [`super::AnyRolling`]).
impl Springs for RollingHistory {
    type Regs<T: Real> = T::Arr<RollingHistory>;
    #[inline(always)]
    fn gather<T: Real>(h: T::Arr<&RollingHistory>) -> T::Arr<RollingHistory> {
        T::arr(|l| *h[l])
    }
    #[inline(always)]
    fn scatter<T: Real>(r: T::Arr<RollingHistory>, h: &mut T::Arr<&mut RollingHistory>) {
        for l in 0..T::LANES {
            *h[l] = r[l];
        }
    }
}
