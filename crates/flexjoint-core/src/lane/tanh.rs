//! `tanh` written once over [`Lane`] (the motor friction's tanh, T-eq. 43): the same bits at
//! every width and with and without `std` (docs/theory.md, T-eq. 57).
//!
//! - |x| < 0.625: Cephes' rational approximation (S. L. Moshier, Cephes Math Library 2.8,
//!   `tanh.c`), tanh x = x + x^3 P(x^2)/Q(x^2), with its published coefficients.
//! - 0.625 <= |x| < 20: tanh |x| = 1 - 2/(1 + e^(2|x|)), e^(2|x|) by FreeBSD msun's `e_exp.c`
//!   (reduction by ln 2 in two parts, its Remez coefficients P1-P5) kept as a sum of two
//!   doubles, and the quotient and difference carried in double-double (TwoSum, Dekker's
//!   product): the result is rounded once at the end, so the error stays near 1/2 ulp where the
//!   plain formula would add the errors of exp, the division and the subtraction (about 1.5 ulp).
//! - |x| >= 20: tanh x rounds to +-1 (1 - tanh 20 < 2^-56); NaN stays NaN.
//!
//! Only +, -, *, /, comparisons and selections, none fused, so each lane of a `Wide` is `f64`.

use super::sine::two_sum;
use super::Lane;

/// Cephes tanh.c: P and Q of tanh x = x + x s P(s)/Q(s), s = x^2, |x| < 0.625.
const P0: f64 = -9.64399179425052238628e-1;
const P1: f64 = -9.92877231001918586564e1;
const P2: f64 = -1.61468768441708447952e3;
const Q0: f64 = 1.12811678491632931402e2;
const Q1: f64 = 2.23548839060100448583e3;
const Q2: f64 = 4.84406305325125486048e3;
/// Where Cephes switches from the rational form to the exponential one.
const SMALL: f64 = 0.625;
/// From here on tanh x is +-1 in double precision.
const ONE_FROM: f64 = 20.0;
/// Below this |x|, tanh x rounds to x (|x|^3/3 < ulp(x)/2); taking x keeps -0.0 and subnormals.
const TINY: f64 = 3.725290298461914e-9; // 2^-28

/// e_exp.c: ln 2 = LN2_HI + LN2_LO (LN2_HI has 32 bits, so k LN2_HI is exact), 1/ln 2, and
/// the Remez coefficients of R(r) = r - r^2 (P1 + ... + P5 r^8) (error < 2^-59).
const LN2_HI: f64 = 6.93147180369123816490e-01; // 0x3FE62E42_FEE00000
const LN2_LO: f64 = 1.90821492927058770002e-10; // 0x3DEA39EF_35793C76
#[allow(clippy::approx_constant)] // e_exp.c's literal, as published (the bits of LOG2_E, asserted below)
const INVLN2: f64 = 1.44269504088896338700e+00; // 0x3FF71547_652B82FE
const E1: f64 = 1.66666666666666019037e-01; // 0x3FC55555_5555553E
const E2: f64 = -2.77777777770155933842e-03; // 0xBF66C16C_16BEBD93
const E3: f64 = 6.61375632143793436117e-05; // 0x3F11566A_AF25DE2C
const E4: f64 = -1.65339022054652515390e-06; // 0xBEBBBD41_C5D26BF1
const E5: f64 = 4.13813679705723846039e-08; // 0x3E663769_72BEA4D0
const TOINT: f64 = 1.5 / f64::EPSILON;
/// Veltkamp's splitting constant 2^27 + 1.
const SPLIT: f64 = 134_217_729.0;

/// tanh x (T-eq. 57).
#[inline(always)]
pub fn tanh<L: Lane>(x: L) -> L {
    let z = x.abs();
    let small = rational(x);
    let large = one_minus_two_over(z);
    let large = L::select(z.lt(L::splat(ONE_FROM)), large, L::splat(1.0));
    let large = L::select(x.lt(L::splat(0.0)), -large, large);
    let t = L::select(z.lt(L::splat(SMALL)), small, large);
    let t = L::select(z.lt(L::splat(TINY)), x, t);
    // NaN compares false everywhere above and came out as 1 or -1; it stays itself.
    L::select(Lane::eq(x, x), t, x + x)
}

/// Cephes: x + x s P(s)/Q(s).
#[inline(always)]
fn rational<L: Lane>(x: L) -> L {
    let s = x * x;
    let p = (L::splat(P0) * s + L::splat(P1)) * s + L::splat(P2);
    let q = ((s + L::splat(Q0)) * s + L::splat(Q1)) * s + L::splat(Q2);
    x + x * s * (p / q)
}

/// 1 - 2/(1 + e^(2z)) for 0.625 <= z < 20, rounded once.
#[inline(always)]
fn one_minus_two_over<L: Lane>(z: L) -> L {
    let (y_hi, y_lo, scale) = exp_parts(z + z);
    // S = e^(2z) = scale (y_hi + y_lo) >= e^1.25; D = 1 + S (Fast2Sum: |S_hi| >= 1).
    let (s_hi, s_lo) = (scale * y_hi, scale * y_lo);
    let d_hi = s_hi + L::splat(1.0);
    let d_lo = ((s_hi - d_hi) + L::splat(1.0)) + s_lo;
    // q = 2/D: q_hi rounded, q_lo from the exact residual 2 - q_hi D_hi.
    let q_hi = L::splat(2.0) / d_hi;
    let (p, e) = two_product(q_hi, d_hi);
    let q_lo = (((L::splat(2.0) - p) - e) - q_hi * d_lo) / d_hi;
    // 1 - q (Fast2Sum: q_hi < 1/2).
    let t_hi = L::splat(1.0) - q_hi;
    let t_lo = ((L::splat(1.0) - t_hi) - q_hi) - q_lo;
    t_hi + t_lo
}

/// e^v = scale (hi + lo) for 1.25 <= v < 40: v = k ln 2 + r, e^r by e_exp.c's rational form,
/// its last sum kept unrounded; scale = 2^k.
#[inline(always)]
fn exp_parts<L: Lane>(v: L) -> (L, L, L) {
    let toint = L::splat(TOINT);
    let k = (v * L::splat(INVLN2) + toint) - toint;
    let hi = v - k * L::splat(LN2_HI);
    let lo = k * L::splat(LN2_LO);
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (L::splat(E1) + t * (L::splat(E2) + t * (L::splat(E3) + t * (L::splat(E4) + t * L::splat(E5)))));
    // e^r = 1 - ((lo - r c/(2 - c)) - hi), the last two differences without rounding error.
    let (w, ew) = two_sum(lo - (r * c) / (L::splat(2.0) - c), -hi);
    let y_hi = L::splat(1.0) - w;
    let y_lo = ((L::splat(1.0) - y_hi) - w) - ew;
    (y_hi, y_lo, pow2(k))
}

/// 2^k for an integer 0 <= k < 64, from k's binary digits (comparisons and selections only).
#[inline(always)]
fn pow2<L: Lane>(mut k: L) -> L {
    let mut scale = L::splat(1.0);
    for (bit, power) in [(32.0, 4294967296.0), (16.0, 65536.0), (8.0, 256.0), (4.0, 16.0), (2.0, 4.0), (1.0, 2.0)] {
        let set = k.ge(L::splat(bit));
        scale = scale * L::select(set, L::splat(power), L::splat(1.0));
        k = k - L::select(set, L::splat(bit), L::splat(0.0));
    }
    scale
}

/// a b = p + e exactly (Dekker, with Veltkamp's split; no fused multiply-add).
#[inline(always)]
fn two_product<L: Lane>(a: L, b: L) -> (L, L) {
    let (a_hi, a_lo) = split(a);
    let (b_hi, b_lo) = split(b);
    let p = a * b;
    let e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo;
    (p, e)
}

#[inline(always)]
fn split<L: Lane>(a: L) -> (L, L) {
    let c = L::splat(SPLIT) * a;
    let hi = c - (c - a);
    (hi, a - hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lane::Wide;

    #[test]
    fn constants_are_the_published_bits() {
        for (value, bits) in [
            (LN2_HI, 0x3FE62E42FEE00000u64),
            (LN2_LO, 0x3DEA39EF35793C76),
            (INVLN2, 0x3FF71547652B82FE),
            (E1, 0x3FC555555555553E),
            (E2, 0xBF66C16C16BEBD93),
            (E3, 0x3F11566AAF25DE2C),
            (E4, 0xBEBBBD41C5D26BF1),
            (E5, 0x3E66376972BEA4D0),
        ] {
            assert_eq!(value.to_bits(), bits, "{value:e}");
        }
        assert_eq!(TINY, 2f64.powi(-28));
        assert_eq!(INVLN2.to_bits(), core::f64::consts::LOG2_E.to_bits());
        for k in 0..64 {
            assert_eq!(pow2(k as f64), 2f64.powi(k), "2^{k}");
        }
    }

    fn arguments() -> Vec<f64> {
        let mut xs = vec![0.0, -0.0, 5e-324, -5e-324, 1e-300, TINY, -TINY, SMALL, -SMALL, ONE_FROM, 19.999, 1e300];
        xs.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN, f64::from_bits(SMALL.to_bits() - 1)]);
        let mut u = 0x2545F4914F6CDD1Du64;
        for i in 0..20_000 {
            u = u.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let unit = (u >> 11) as f64 / (1u64 << 53) as f64;
            xs.push((2.0 * unit - 1.0) * [0.7, 3.0, 25.0][i % 3]);
        }
        xs
    }

    #[test]
    fn every_lane_of_a_wide_is_the_scalar_function_bit_for_bit() {
        let xs = arguments();
        for chunk in xs.chunks(8) {
            let w4 = tanh(Wide::<4>::from_fn(|i| chunk[i % chunk.len()]));
            let w8 = tanh(Wide::<8>::from_fn(|i| chunk[i % chunk.len()]));
            for i in 0..8 {
                let want = tanh(chunk[i % chunk.len()]).to_bits();
                assert_eq!(w8.lane(i).to_bits(), want, "lane {i} of 8 at {:e}", chunk[i % chunk.len()]);
                if i < 4 {
                    assert_eq!(w4.lane(i).to_bits(), want, "lane {i} of 4");
                }
            }
        }
    }

    /// Within 2 ulps of libm (itself within 2 ulps); the bound against the exact value is
    /// tests/test_elementary.py's.
    #[test]
    fn close_to_libm_and_odd() {
        for x in arguments() {
            let (ours, theirs) = (tanh(x), libm::tanh(x));
            if x.is_nan() {
                assert!(ours.is_nan());
                continue;
            }
            let ulps = (ours.to_bits() as i64 - theirs.to_bits() as i64).abs();
            assert!(ulps <= 2, "tanh({x:e}) = {ours:e}, libm {theirs:e}");
            assert_eq!(tanh(-x).to_bits(), (-ours).to_bits(), "odd at {x:e}");
        }
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        assert_eq!(tanh(f64::NEG_INFINITY), -1.0);
        assert_eq!(tanh(5e-324), 5e-324);
    }
}
