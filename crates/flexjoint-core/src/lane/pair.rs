//! Two lanes of one type side by side, as one lane twice as wide: the batch's kernels step two
//! vector registers of runs at once, so that the out-of-order processor overlaps their
//! dependency chains (the sine's polynomial, the divisions), which one register alone leaves
//! waiting on each other's latency.

use core::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use super::Lane;

/// `L::WIDTH` runs in `.0`, the next `L::WIDTH` in `.1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair<L>(pub L, pub L);

/// The masks of the two halves of a [`Pair`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairMask<M>(pub M, pub M);

macro_rules! both {
    ($ty:ident, $bound:ident, $trait:ident, $method:ident) => {
        impl<T: $bound> $trait for $ty<T> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                $ty(self.0.$method(o.0), self.1.$method(o.1))
            }
        }
    };
}
both!(Pair, Lane, Add, add);
both!(Pair, Lane, Sub, sub);
both!(Pair, Lane, Mul, mul);
both!(Pair, Lane, Div, div);

/// The bound of a mask type, for [`both`].
pub trait MaskBits: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {}
impl<M: Copy + BitAnd<Output = M> + BitOr<Output = M> + Not<Output = M>> MaskBits for M {}
both!(PairMask, MaskBits, BitAnd, bitand);
both!(PairMask, MaskBits, BitOr, bitor);

impl<M: MaskBits> Not for PairMask<M> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        PairMask(!self.0, !self.1)
    }
}

impl<L: Lane> Neg for Pair<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Pair(-self.0, -self.1)
    }
}

impl<L: Lane> AddAssign for Pair<L> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<L: Lane> SubAssign for Pair<L> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<L: Lane> MulAssign for Pair<L> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

macro_rules! compare {
    ($method:ident) => {
        #[inline(always)]
        fn $method(self, o: Self) -> Self::Mask {
            PairMask(self.0.$method(o.0), self.1.$method(o.1))
        }
    };
}

impl<L: Lane> Lane for Pair<L> {
    type Mask = PairMask<L::Mask>;
    const WIDTH: usize = 2 * L::WIDTH;
    const NEEDS_INLINING: bool = L::NEEDS_INLINING;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        Pair(L::splat(value), L::splat(value))
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let first = L::from_fn(&mut f);
        Pair(first, L::from_fn(|i| f(L::WIDTH + i)))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        if i < L::WIDTH {
            self.0.lane(i)
        } else {
            self.1.lane(i - L::WIDTH)
        }
    }
    #[inline(always)]
    fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        Pair(self.0.map(&mut f), self.1.map(f))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pair(self.0.abs(), self.1.abs())
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pair(self.0.sqrt(), self.1.sqrt())
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        Pair(self.0.copysign(sign.0), self.1.copysign(sign.1))
    }
    compare!(lt);
    compare!(le);
    compare!(gt);
    compare!(ge);
    compare!(eq);
    #[inline(always)]
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self {
        Pair(L::select(mask.0, a.0, b.0), L::select(mask.1, a.1, b.1))
    }
    #[inline(always)]
    fn any(mask: Self::Mask) -> bool {
        L::any(mask.0) | L::any(mask.1)
    }
    #[inline(always)]
    fn all(mask: Self::Mask) -> bool {
        L::all(mask.0) & L::all(mask.1)
    }
    #[inline(always)]
    fn mask_splat(value: bool) -> Self::Mask {
        PairMask(L::mask_splat(value), L::mask_splat(value))
    }
    #[inline(always)]
    fn mask_lane(mask: Self::Mask, i: usize) -> bool {
        if i < L::WIDTH {
            L::mask_lane(mask.0, i)
        } else {
            L::mask_lane(mask.1, i - L::WIDTH)
        }
    }
}
