//! Lanes of x86-64 vector registers: [`F64x8`] (AVX-512F, eight runs) and [`F64x4`] (AVX,
//! four runs), each operation one intrinsic that IEEE 754 rounds exactly lane by lane, as the
//! scalar operation. Comparisons are the ordered, quiet ones (false with a NaN), as `<` on f64.
//!
//! These types may only be made where the processor has the instructions: the batch engine
//! creates them only in code it compiles with those instructions enabled, after checking the
//! processor at run time. Their methods are written as `#[inline(always)]` wrappers of the
//! intrinsics, so that LLVM inlines the whole loop, intrinsics included, into that code.

use core::arch::x86_64::*;
use core::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

use super::Lane;

/// Eight f64 lanes in an AVX-512 register.
#[derive(Clone, Copy)]
pub struct F64x8(__m512d);

/// Four f64 lanes in an AVX register.
#[derive(Clone, Copy)]
pub struct F64x4(__m256d);

/// The truth values of four lanes: all bits set or none, per lane, as AVX compares give them.
#[derive(Clone, Copy)]
pub struct Mask4(__m256d);

macro_rules! arithmetic {
    ($ty:ident, $add:ident, $sub:ident, $mul:ident, $div:ident) => {
        impl Add for $ty {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                // SAFETY: a value of this type exists only where the processor has the
                // instructions (module docs).
                unsafe { $ty($add(self.0, o.0)) }
            }
        }
        impl Sub for $ty {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                // SAFETY: as for `add`.
                unsafe { $ty($sub(self.0, o.0)) }
            }
        }
        impl Mul for $ty {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                // SAFETY: as for `add`.
                unsafe { $ty($mul(self.0, o.0)) }
            }
        }
        impl Div for $ty {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                // SAFETY: as for `add`.
                unsafe { $ty($div(self.0, o.0)) }
            }
        }
        impl AddAssign for $ty {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
        impl SubAssign for $ty {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                *self = *self - o;
            }
        }
        impl MulAssign for $ty {
            #[inline(always)]
            fn mul_assign(&mut self, o: Self) {
                *self = *self * o;
            }
        }
        impl PartialEq for $ty {
            fn eq(&self, other: &Self) -> bool {
                self.to_array() == other.to_array()
            }
        }
        impl core::fmt::Debug for $ty {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                self.to_array().fmt(f)
            }
        }
    };
}
arithmetic!(F64x8, _mm512_add_pd, _mm512_sub_pd, _mm512_mul_pd, _mm512_div_pd);
arithmetic!(F64x4, _mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd);

impl F64x8 {
    #[inline(always)]
    fn to_array(self) -> [f64; 8] {
        let mut out = [0.0; 8];
        // SAFETY: as for `add`; the store is unaligned and to 8 values.
        unsafe { _mm512_storeu_pd(out.as_mut_ptr(), self.0) };
        out
    }

    /// The lanes' bit patterns and the sign bit.
    #[inline(always)]
    fn bits(self) -> (__m512i, __m512i) {
        // SAFETY: as for `add`.
        unsafe { (_mm512_castpd_si512(self.0), _mm512_set1_epi64(i64::MIN)) }
    }
}

impl Neg for F64x8 {
    type Output = Self;
    /// The sign bit flipped, as scalar negation.
    #[inline(always)]
    fn neg(self) -> Self {
        let (bits, sign) = self.bits();
        // SAFETY: as for `add`.
        unsafe { F64x8(_mm512_castsi512_pd(_mm512_xor_epi64(bits, sign))) }
    }
}

impl F64x4 {
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: as for `add`; the store is unaligned and to 4 values.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
        out
    }
}

impl Neg for F64x4 {
    type Output = Self;
    /// The sign bit flipped, as scalar negation.
    #[inline(always)]
    fn neg(self) -> Self {
        // SAFETY: as for `add`.
        unsafe { F64x4(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))) }
    }
}

impl Lane for F64x8 {
    /// One bit per lane, as AVX-512 compares give them.
    type Mask = u8;
    const WIDTH: usize = 8;
    const NEEDS_INLINING: bool = true;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        // SAFETY: as for `add`.
        unsafe { F64x8(_mm512_set1_pd(value)) }
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        let values: [f64; 8] = core::array::from_fn(f);
        // SAFETY: as for `add`; the load is unaligned and of 8 values.
        unsafe { F64x8(_mm512_loadu_pd(values.as_ptr())) }
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn abs(self) -> Self {
        let (bits, sign) = self.bits();
        // SAFETY: as for `add`.
        unsafe { F64x8(_mm512_castsi512_pd(_mm512_andnot_epi64(sign, bits))) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: as for `add`.
        unsafe { F64x8(_mm512_sqrt_pd(self.0)) }
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        let (magnitude, bit) = self.abs().bits();
        let (of_sign, _) = sign.bits();
        // SAFETY: as for `add`.
        unsafe { F64x8(_mm512_castsi512_pd(_mm512_or_epi64(magnitude, _mm512_and_epi64(of_sign, bit)))) }
    }
    #[inline(always)]
    fn lt(self, other: Self) -> u8 {
        // SAFETY: as for `add`.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn le(self, other: Self) -> u8 {
        // SAFETY: as for `add`.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn gt(self, other: Self) -> u8 {
        // SAFETY: as for `add`.
        unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn ge(self, other: Self) -> u8 {
        // SAFETY: as for `add`.
        unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn eq(self, other: Self) -> u8 {
        // SAFETY: as for `add`.
        unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.0, other.0) }
    }
    #[inline(always)]
    fn select(mask: u8, a: Self, b: Self) -> Self {
        // SAFETY: as for `add`. The blend takes its second operand where the mask is set.
        unsafe { F64x8(_mm512_mask_blend_pd(mask, b.0, a.0)) }
    }
    #[inline(always)]
    fn any(mask: u8) -> bool {
        mask != 0
    }
    #[inline(always)]
    fn all(mask: u8) -> bool {
        mask == u8::MAX
    }
    #[inline(always)]
    fn mask_splat(value: bool) -> u8 {
        if value {
            u8::MAX
        } else {
            0
        }
    }
    #[inline(always)]
    fn mask_lane(mask: u8, i: usize) -> bool {
        mask >> i & 1 == 1
    }
}

impl BitAnd for Mask4 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_and_pd(self.0, o.0)) }
    }
}

impl BitOr for Mask4 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_or_pd(self.0, o.0)) }
    }
}

impl Not for Mask4 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1)))) }
    }
}

impl Mask4 {
    /// Bit i set where lane i is true.
    #[inline(always)]
    fn bits(self) -> i32 {
        // SAFETY: as for `add`.
        unsafe { _mm256_movemask_pd(self.0) }
    }
}

impl PartialEq for Mask4 {
    fn eq(&self, other: &Self) -> bool {
        self.bits() == other.bits()
    }
}

impl core::fmt::Debug for Mask4 {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Mask4({:04b})", self.bits())
    }
}

impl Lane for F64x4 {
    type Mask = Mask4;
    const WIDTH: usize = 4;
    const NEEDS_INLINING: bool = true;

    #[inline(always)]
    fn splat(value: f64) -> Self {
        // SAFETY: as for `add`.
        unsafe { F64x4(_mm256_set1_pd(value)) }
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        let values: [f64; 4] = core::array::from_fn(f);
        // SAFETY: as for `add`; the load is unaligned and of 4 values.
        unsafe { F64x4(_mm256_loadu_pd(values.as_ptr())) }
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: as for `add`.
        unsafe { F64x4(_mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0)) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: as for `add`.
        unsafe { F64x4(_mm256_sqrt_pd(self.0)) }
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        // SAFETY: as for `add`.
        unsafe { F64x4(_mm256_or_pd(self.abs().0, _mm256_and_pd(sign.0, _mm256_set1_pd(-0.0)))) }
    }
    #[inline(always)]
    fn lt(self, other: Self) -> Mask4 {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, other.0)) }
    }
    #[inline(always)]
    fn le(self, other: Self) -> Mask4 {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_cmp_pd::<_CMP_LE_OQ>(self.0, other.0)) }
    }
    #[inline(always)]
    fn gt(self, other: Self) -> Mask4 {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_cmp_pd::<_CMP_GT_OQ>(self.0, other.0)) }
    }
    #[inline(always)]
    fn ge(self, other: Self) -> Mask4 {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_cmp_pd::<_CMP_GE_OQ>(self.0, other.0)) }
    }
    #[inline(always)]
    fn eq(self, other: Self) -> Mask4 {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_cmp_pd::<_CMP_EQ_OQ>(self.0, other.0)) }
    }
    #[inline(always)]
    fn select(mask: Mask4, a: Self, b: Self) -> Self {
        // SAFETY: as for `add`. The blend takes its second operand where the mask is set.
        unsafe { F64x4(_mm256_blendv_pd(b.0, a.0, mask.0)) }
    }
    #[inline(always)]
    fn any(mask: Mask4) -> bool {
        mask.bits() != 0
    }
    #[inline(always)]
    fn all(mask: Mask4) -> bool {
        mask.bits() == 0b1111
    }
    #[inline(always)]
    fn mask_splat(value: bool) -> Mask4 {
        // SAFETY: as for `add`.
        unsafe { Mask4(_mm256_castsi256_pd(_mm256_set1_epi64x(if value { -1 } else { 0 }))) }
    }
    #[inline(always)]
    fn mask_lane(mask: Mask4, i: usize) -> bool {
        mask.bits() >> i & 1 == 1
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::lane::{sin, tanh, Pair};

    /// Arguments with every kind of value a loop meets: ordinary, huge, tiny, signed zeros,
    /// infinities and NaN.
    const VALUES: [f64; 16] = [1.5, -2.25, 1e-300, -0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 7.0, -1e300, 3.0e5, 0.785, -1.57, 2.0, 1e-8, 123.456];

    /// Every operation of `L`, lane by lane, against the scalar one, bit for bit.
    fn lanes_are_scalar<L: Lane>() {
        for shift in 0..VALUES.len() {
            let a_of = |i: usize| VALUES[(i + shift) % VALUES.len()];
            let b_of = |i: usize| VALUES[(3 * i + shift + 5) % VALUES.len()];
            let (a, b) = (L::from_fn(a_of), L::from_fn(b_of));
            for i in 0..L::WIDTH {
                let (x, y) = (a_of(i), b_of(i));
                let same = |got: L, want: f64, what: &str| assert_eq!(got.lane(i).to_bits(), want.to_bits(), "{what} of {x}, {y}");
                same(a + b, x + y, "+");
                same(a - b, x - y, "-");
                same(a * b, x * y, "*");
                same(a / b, x / y, "/");
                same(-a, -x, "neg");
                same(a.abs(), Lane::abs(x), "abs");
                same(a.sqrt(), Lane::sqrt(x), "sqrt");
                same(a.copysign(b), Lane::copysign(x, y), "copysign");
                same(L::select(a.lt(b), a, b), if x < y { x } else { y }, "select lt");
                same(L::select(a.le(b), a, b), if x <= y { x } else { y }, "select le");
                same(L::select(a.gt(b), a, b), if x > y { x } else { y }, "select gt");
                same(L::select(a.ge(b), a, b), if x >= y { x } else { y }, "select ge");
                same(L::select(a.eq(b), a, b), if x == y { x } else { y }, "select eq");
                same(sin(a), sin(x), "sin");
                same(tanh(a), tanh(x), "tanh");
                assert_eq!(L::mask_lane(!a.lt(b), i), !(x < y));
                assert_eq!(L::mask_lane(a.lt(b) | a.gt(b), i), x < y || x > y);
                assert_eq!(L::mask_lane(a.lt(b) & a.le(b), i), x < y);
            }
            assert_eq!(L::any(a.lt(b)), (0..L::WIDTH).any(|i| a_of(i) < b_of(i)));
            assert_eq!(L::all(a.lt(b)), (0..L::WIDTH).all(|i| a_of(i) < b_of(i)));
        }
        assert!(L::all(L::mask_splat(true)) && !L::any(L::mask_splat(false)));
    }

    #[test]
    fn every_lane_of_the_vector_types_is_the_scalar_operation() {
        // Even widths go two lanes at a time in SSE2 registers, odd ones one at a time.
        lanes_are_scalar::<crate::lane::Wide<4>>();
        lanes_are_scalar::<crate::lane::Wide<3>>();
        lanes_are_scalar::<Pair<crate::lane::Wide<4>>>();
        if std::is_x86_feature_detected!("avx2") {
            lanes_are_scalar::<F64x4>();
            lanes_are_scalar::<Pair<F64x4>>();
        }
        if std::is_x86_feature_detected!("avx512f") {
            lanes_are_scalar::<F64x8>();
            lanes_are_scalar::<Pair<F64x8>>();
        }
    }
}
