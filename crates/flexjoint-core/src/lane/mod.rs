//! The number type of one lane of the closed loop: `f64` for a single run, a vector of runs
//! side by side for a batch ([`Wide<N>`], `x86::F64x8`, `x86::F64x4`, [`Pair`] of them).
//!
//! Every block, the plant, the integrator and the metrics are written once over [`Lane`]. Only
//! operations that IEEE 754 rounds exactly (+, -, *, /, sqrt, comparisons, selections) are in
//! the trait, and no fused multiply-add: each lane of a vector computes exactly what `f64`
//! computes, so a batch row equals its single run by construction. Transcendental functions
//! are our own polynomials over these operations (`sin`, `cos`, `tanh`), the same arithmetic
//! at every width and with and without `std`.
//!
//! Why our own small trait and not a crate: `wide` chooses AVX only at compile time and its
//! transcendental functions are not the scalar ones; `pulp` dispatches at run time but through
//! closures over its own `Simd` trait, which every block would have to be written against;
//! simba's traits are large and evaluate transcendental functions lane by lane with the
//! platform's `sin`. [`Wide`] is a plain array, portable; LLVM's vectoriser keeps it scalar in
//! the loop (docs/performance.md), so on x86-64 its arithmetic, comparisons and selections go
//! two lanes at a time in SSE2 registers, which every x86-64 processor has. The batch's kernels use `x86`'s register
//! types, one intrinsic per operation, compiled with AVX2/AVX-512 enabled and chosen at run
//! time.

pub mod angles;
mod isa;
pub mod pair;
pub mod sine;
pub mod tanh;
#[cfg(target_arch = "x86_64")]
pub mod x86;

pub(crate) use angles::sin_cos_8;
pub(crate) use isa::{isa_dispatch, Isa};
pub use pair::Pair;
pub use sine::{cos, sin, sin_cos};
pub use tanh::tanh;

use core::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// A number type the loop can run on: one run (`f64`) or several side by side.
pub trait Lane:
    Copy
    + core::fmt::Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// One truth value per lane.
    type Mask: Copy + core::fmt::Debug + PartialEq + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask> + Not<Output = Self::Mask>;
    /// Number of runs side by side.
    const WIDTH: usize;
    /// Its operations are intrinsics of an instruction set that only the functions of
    /// `isa_dispatch` are compiled with, the batch's kernels among them (`x86`'s types): code
    /// on it runs at speed only where inlined into one of them. A function of its own
    /// (`#[inline(never)]`) is compiled without that set, and calls every intrinsic out of line.
    const NEEDS_INLINING: bool = false;

    /// Every lane `value`.
    fn splat(value: f64) -> Self;
    /// Lane i is `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// The value of lane `i`.
    fn lane(self, i: usize) -> f64;
    /// Each lane through the scalar function `f` (for the rare lanes that leave the vector
    /// path, e.g. huge sine arguments).
    #[inline(always)]
    fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        Self::from_fn(|i| f(self.lane(i)))
    }

    fn abs(self) -> Self;
    fn sqrt(self) -> Self;
    /// As `f64::clamp`: `lo` below, `hi` above, the value itself otherwise (NaN included).
    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        Self::select(self.lt(lo), lo, Self::select(self.gt(hi), hi, self))
    }
    /// sign with sign(0) = 0 (and of NaN): 1, -1 or 0 by lane.
    #[inline(always)]
    fn signum0(self) -> Self {
        let zero = Self::splat(0.0);
        Self::select(self.gt(zero), Self::splat(1.0), Self::select(self.lt(zero), Self::splat(-1.0), zero))
    }
    /// |self| with the sign of `sign`, as `f64::copysign`.
    fn copysign(self, sign: Self) -> Self;
    /// The smaller of two, lane by lane, as `f64::min` is for non-NaN values (`a < b ? a : b`).
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        Self::select(self.lt(other), self, other)
    }
    /// `a > b ? a : b`.
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        Self::select(self.gt(other), self, other)
    }

    fn lt(self, other: Self) -> Self::Mask;
    fn le(self, other: Self) -> Self::Mask;
    fn gt(self, other: Self) -> Self::Mask;
    fn ge(self, other: Self) -> Self::Mask;
    fn eq(self, other: Self) -> Self::Mask;
    /// `mask ? a : b`, lane by lane.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// True if any lane of `mask` is true.
    fn any(mask: Self::Mask) -> bool;
    /// True if every lane of `mask` is true.
    fn all(mask: Self::Mask) -> bool;
    /// The mask with every lane `value`.
    fn mask_splat(value: bool) -> Self::Mask;
    /// Lane i of `mask`.
    fn mask_lane(mask: Self::Mask, i: usize) -> bool;
    /// The mask whose lane i is `f(i)`.
    #[inline(always)]
    fn mask_from_fn(mut f: impl FnMut(usize) -> bool) -> Self::Mask {
        Self::from_fn(|i| if f(i) { 1.0 } else { 0.0 }).eq(Self::splat(1.0))
    }
}

impl Lane for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _i: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::from_bits(self.to_bits() & !(1u64 << 63))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        crate::math::sqrt(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::from_bits((self.to_bits() & !(1u64 << 63)) | (sign.to_bits() & (1u64 << 63)))
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn ge(self, other: Self) -> bool {
        self >= other
    }
    #[inline(always)]
    fn eq(self, other: Self) -> bool {
        self == other
    }
    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn all(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn mask_splat(value: bool) -> bool {
        value
    }
    #[inline(always)]
    fn mask_lane(mask: bool, _i: usize) -> bool {
        mask
    }
}

/// N runs side by side: a plain array, 64-byte aligned, that LLVM vectorises.
#[derive(Clone, Copy, PartialEq, Debug)]
#[repr(C, align(64))]
pub struct Wide<const N: usize>(pub [f64; N]);

/// One truth value per lane of a [`Wide`], as SSE2's comparisons leave it: every bit of the
/// lane set for true, none for false. A selection is then three bitwise operations, two lanes
/// at a time, where a `bool` per lane took a branch per lane (docs/performance.md).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct WideMask<const N: usize>(pub [u64; N]);

/// A lane of a [`WideMask`] that is true.
const TRUE_BITS: u64 = u64::MAX;

/// `truth` as a lane of a [`WideMask`].
#[inline(always)]
fn lane_bits(truth: bool) -> u64 {
    if truth {
        TRUE_BITS
    } else {
        0
    }
}

/// `impl $trait for $ty<N>`: the operation lane by lane.
macro_rules! lanewise {
    ($ty:ident, $trait:ident, $method:ident, $op:tt) => {
        impl<const N: usize> $trait for $ty<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                let mut out = self.0;
                for i in 0..N {
                    out[i] = self.0[i] $op other.0[i];
                }
                $ty(out)
            }
        }
    };
}

/// `$out` with its lanes k, k + 1 set to `$f` for each even k < N, where each `$x` holds lanes
/// k, k + 1 of its array `$a` in an SSE2 register (arrays of N 64-bit lanes, N even).
#[cfg(target_arch = "x86_64")]
macro_rules! by_pairs {
    ($out:expr; $($x:ident = $a:expr),+ => $f:expr) => {{
        #[allow(unused_imports)]
        use core::arch::x86_64::*;
        let mut out = $out;
        let mut k = 0;
        while k < N {
            // SAFETY: k + 1 < N (N even): the loads and the store are in bounds; SSE2 is part
            // of x86-64, and every lane is 64 bits.
            unsafe {
                $(let $x = _mm_loadu_pd($a.as_ptr().add(k).cast::<f64>());)+
                _mm_storeu_pd(out.as_mut_ptr().add(k).cast::<f64>(), $f);
            }
            k += 2;
        }
        out
    }};
}

/// `impl $trait for Wide<N>`: the operation lane by lane, two lanes at a time in SSE2
/// registers where N is even on x86-64 (its baseline: every such processor has them). Each lane
/// of `$sse` is the scalar operation, the same bits. LLVM unrolls the lane loop of [`lanewise`]
/// fully, and the workspace builds without SLP vectorisation (`.cargo/config.toml`), so nothing
/// packs its scalars again: the chain's loop on `Wide<8>` took eight scalar operations for one
/// (docs/performance.md).
macro_rules! pairwise {
    ($trait:ident, $method:ident, $op:tt, $sse:ident) => {
        impl<const N: usize> $trait for Wide<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                #[cfg(target_arch = "x86_64")]
                if N % 2 == 0 {
                    return Wide(by_pairs!(self.0; x = self.0, y = other.0 => $sse(x, y)));
                }
                let mut out = self.0;
                for i in 0..N {
                    out[i] = self.0[i] $op other.0[i];
                }
                Wide(out)
            }
        }
    };
}
pairwise!(Add, add, +, _mm_add_pd);
pairwise!(Sub, sub, -, _mm_sub_pd);
pairwise!(Mul, mul, *, _mm_mul_pd);
pairwise!(Div, div, /, _mm_div_pd);
lanewise!(WideMask, BitAnd, bitand, &);
lanewise!(WideMask, BitOr, bitor, |);

impl<const N: usize> AddAssign for Wide<N> {
    #[inline(always)]
    fn add_assign(&mut self, other: Self) {
        *self = *self + other;
    }
}
impl<const N: usize> SubAssign for Wide<N> {
    #[inline(always)]
    fn sub_assign(&mut self, other: Self) {
        *self = *self - other;
    }
}
impl<const N: usize> MulAssign for Wide<N> {
    #[inline(always)]
    fn mul_assign(&mut self, other: Self) {
        *self = *self * other;
    }
}

impl<const N: usize> Neg for Wide<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        #[cfg(target_arch = "x86_64")]
        if N % 2 == 0 {
            return Wide(by_pairs!(self.0; x = self.0 => _mm_xor_pd(x, _mm_set1_pd(-0.0))));
        }
        Wide(self.0.map(|v| -v))
    }
}

impl<const N: usize> Not for WideMask<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        WideMask(self.0.map(|m| !m))
    }
}

/// A comparison lane by lane: SSE2's `$sse` two lanes at a time where N is even on x86-64
/// (false where either is NaN, as `$op`), `$op` one lane at a time otherwise.
macro_rules! compare {
    ($method:ident, $op:tt, $sse:ident) => {
        #[inline(always)]
        fn $method(self, other: Self) -> WideMask<N> {
            #[cfg(target_arch = "x86_64")]
            if N % 2 == 0 {
                return WideMask(by_pairs!([0u64; N]; x = self.0, y = other.0 => $sse(x, y)));
            }
            let mut out = [0; N];
            for i in 0..N {
                out[i] = lane_bits(self.0[i] $op other.0[i]);
            }
            WideMask(out)
        }
    };
}

impl<const N: usize> Lane for Wide<N> {
    type Mask = WideMask<N>;
    const WIDTH: usize = N;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        Wide([value; N])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Wide(core::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn abs(self) -> Self {
        #[cfg(target_arch = "x86_64")]
        if N % 2 == 0 {
            return Wide(by_pairs!(self.0; x = self.0 => _mm_andnot_pd(_mm_set1_pd(-0.0), x)));
        }
        Wide(self.0.map(Lane::abs))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Wide(self.0.map(Lane::sqrt))
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        #[cfg(target_arch = "x86_64")]
        if N % 2 == 0 {
            // The sign bit of `sign`, the others of `self`.
            return Wide(by_pairs!(self.0; x = self.0, y = sign.0 => _mm_or_pd(_mm_andnot_pd(_mm_set1_pd(-0.0), x), _mm_and_pd(_mm_set1_pd(-0.0), y))));
        }
        let mut out = self.0;
        for i in 0..N {
            out[i] = Lane::copysign(self.0[i], sign.0[i]);
        }
        Wide(out)
    }
    compare!(lt, <, _mm_cmplt_pd);
    compare!(le, <=, _mm_cmple_pd);
    compare!(gt, >, _mm_cmpgt_pd);
    compare!(ge, >=, _mm_cmpge_pd);
    compare!(eq, ==, _mm_cmpeq_pd);
    /// (mask & a) | (!mask & b), bit by bit: a lane's bits whole from `a` or `b`.
    #[inline(always)]
    fn select(mask: WideMask<N>, a: Self, b: Self) -> Self {
        #[cfg(target_arch = "x86_64")]
        if N % 2 == 0 {
            return Wide(by_pairs!(b.0; m = mask.0, x = a.0, y = b.0 => _mm_or_pd(_mm_and_pd(m, x), _mm_andnot_pd(m, y))));
        }
        let mut out = b.0;
        for i in 0..N {
            let m = mask.0[i];
            out[i] = f64::from_bits((a.0[i].to_bits() & m) | (b.0[i].to_bits() & !m));
        }
        Wide(out)
    }
    #[inline(always)]
    fn any(mask: WideMask<N>) -> bool {
        mask.0.iter().fold(0, |acc, &m| acc | m) != 0
    }
    #[inline(always)]
    fn all(mask: WideMask<N>) -> bool {
        mask.0.iter().fold(TRUE_BITS, |acc, &m| acc & m) != 0
    }
    #[inline(always)]
    fn mask_splat(value: bool) -> WideMask<N> {
        WideMask([lane_bits(value); N])
    }
    #[inline(always)]
    fn mask_lane(mask: WideMask<N>, i: usize) -> bool {
        mask.0[i] != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wide(v: [f64; 4]) -> Wide<4> {
        Wide(v)
    }

    #[test]
    fn each_lane_of_a_wide_is_the_scalar_operation() {
        let a = [1.5, -2.25, 1e-300, f64::INFINITY];
        let b = [3.0, 7.0, -1e300, 2.0];
        let (wa, wb) = (wide(a), wide(b));
        for i in 0..4 {
            assert_eq!((wa + wb).lane(i).to_bits(), (a[i] + b[i]).to_bits());
            assert_eq!((wa - wb).lane(i).to_bits(), (a[i] - b[i]).to_bits());
            assert_eq!((wa * wb).lane(i).to_bits(), (a[i] * b[i]).to_bits());
            assert_eq!((wa / wb).lane(i).to_bits(), (a[i] / b[i]).to_bits());
            assert_eq!((-wa).lane(i).to_bits(), (-a[i]).to_bits());
            assert_eq!(wa.sqrt().lane(i).to_bits(), Lane::sqrt(a[i]).to_bits());
            assert_eq!(wa.abs().lane(i), a[i].abs());
            assert_eq!(Wide::<4>::mask_lane(wa.lt(wb), i), a[i] < b[i]);
            assert_eq!(Wide::select(wa.lt(wb), wa, wb).lane(i), if a[i] < b[i] { a[i] } else { b[i] });
        }
        assert!(Wide::<4>::any(wa.lt(wb)) && !Wide::<4>::all(wa.lt(wb)));
    }

    /// +, -, * and / (and their assignments) of every lane at widths even (two lanes at a time
    /// in SSE2 registers on x86-64) and odd (one at a time): the scalar operation's bits (a NaN
    /// for a NaN), with zeros of both signs, subnormals, infinities and NaN among the operands.
    #[test]
    fn arithmetic_has_the_scalar_bits_at_every_width() {
        fn check<const N: usize>() {
            let values = [1.5, -0.0, 0.0, 5e-324, -2.25e-310, f64::INFINITY, f64::NAN, -7.0, 1e300, 3.0, -1e-300];
            let a: [f64; N] = core::array::from_fn(|i| values[i % values.len()]);
            let b: [f64; N] = core::array::from_fn(|i| values[(i * 5 + 3) % values.len()]);
            let (wa, wb) = (Wide(a), Wide(b));
            type Scalar = fn(f64, f64) -> f64;
            let ops: [(Wide<N>, Scalar); 4] = [(wa + wb, |x, y| x + y), (wa - wb, |x, y| x - y), (wa * wb, |x, y| x * y), (wa / wb, |x, y| x / y)];
            // A NaN's sign and payload are not the operation's (Rust leaves them open, and a
            // result the compiler computes, 0 / 0 here, need not have the processor's bits).
            let same = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
            for (k, (ours, scalar)) in ops.iter().enumerate() {
                for i in 0..N {
                    let (x, y) = (ours.lane(i), scalar(a[i], b[i]));
                    assert!(same(x, y), "N = {N}, op {k}, lane {i}: {x:e} {y:e}");
                }
            }
            let (mut added, mut subtracted, mut multiplied) = (wa, wa, wa);
            added += wb;
            subtracted -= wb;
            multiplied *= wb;
            for (assigned, binary) in [(added, wa + wb), (subtracted, wa - wb), (multiplied, wa * wb)] {
                assert!((0..N).all(|i| same(assigned.lane(i), binary.lane(i))), "N = {N}");
            }
        }
        check::<1>();
        check::<3>();
        check::<4>();
        check::<8>();
        check::<16>();
    }

    #[test]
    fn a_nan_compares_false_in_every_lane() {
        let nan = Wide::<4>::splat(f64::NAN);
        assert!(!Wide::<4>::any(nan.le(Wide::splat(1.0))));
        assert!(Wide::<4>::all(!nan.le(Wide::splat(1.0))));
    }
}
