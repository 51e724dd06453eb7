//! `sin` and `cos` written once over [`Lane`]: the same bits for one run (`f64`), for every lane
//! of a batch (`Wide<N>`), with and without `std` (docs/theory.md, T-eqs. 54-56).
//!
//! The algorithm and every coefficient are those of FreeBSD's msun (`k_sin.c`, `k_cos.c`,
//! `e_rem_pio2.c`, Sun Microsystems 1993), as musl (`src/math/__sin.c`, `__cos.c`,
//! `__rem_pio2.c`) and the Rust `libm` crate port them; those kernels are documented to err by
//! less than 1 ulp. What differs is only the control flow, so that a vector of arguments takes
//! one path:
//!
//! - the argument is reduced by pi/2 for every |x| < 2^20 pi/2 (msun switches between several
//!   reductions by size): pi/2 in two parts (Cody-Waite), or, for the lanes close to a multiple
//!   of pi/2, in three 33-bit parts and a tail with the differences carried exactly by TwoSum;
//!   the quadrant is rounded arithmetically;
//! - the quadrant selects a kernel and its sign lane by lane (both kernels are evaluated only
//!   when the lanes need different ones);
//! - the few lanes outside (huge |x|, where msun uses Payne-Hanek reduction, and inf, NaN) are
//!   handed lane by lane to `libm::sin` / `libm::cos`, the same call for every width.
//!
//! Only +, -, *, /, comparisons and selections, none fused: every operation is rounded once, as
//! IEEE 754 prescribes, so each lane of a `Wide` computes exactly what `f64` computes.

use super::Lane;

/// 1.5 * 2^52: adding and subtracting it rounds |v| < 2^51 to the nearest integer (ties to even).
const TOINT: f64 = 1.5 / f64::EPSILON;
/// 2/pi (0x3FE45F30_6DC9C883): e_rem_pio2.c's literal, kept as published (the bits of
/// `FRAC_2_PI`, asserted below).
#[allow(clippy::approx_constant)]
const INVPIO2: f64 = 6.36619772367581382433e-01;
/// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T: three parts of 33 bits (so n * part is exact for
/// |n| <= 2^20) and the rest (e_rem_pio2.c: pio2_1, pio2_2, pio2_3, pio2_3t).
const PIO2_1: f64 = 1.57079632673412561417e+00; // 0x3FF921FB_54400000
/// pi/2 - PIO2_1 (e_rem_pio2.c: pio2_1t), for the one-round reduction.
const PIO2_1T: f64 = 6.07710050650619224932e-11; // 0x3DD0B461_1A626331
const PIO2_2: f64 = 6.07710050630396597660e-11; // 0x3DD0B461_1A600000
const PIO2_3: f64 = 2.02226624871116645580e-21; // 0x3BA3198A_2E000000
const PIO2_3T: f64 = 8.47842766036889956997e-32; // 0x397B839A_252049C1

/// The one-round reduction is used where |hi| CLOSE >= |x|: e_rem_pio2.c takes its second round
/// when the exponents of x and of the reduced argument differ by more than 16, which implies
/// |hi| 2^15 < |x|.
const CLOSE: f64 = 32768.0;
/// Below this |x| the reduction above is exact (|n| <= 2^20): 2^20 pi/2 rounded down to the
/// bound msun's __rem_pio2 uses for its "medium" case (0x413921FB_00000000 = 1,647,099).
pub const REDUCTION_LIMIT: f64 = 1_647_099.0;
/// Below this |x|, sin x rounds to x and cos x to 1 (k_sin.c / s_sin.c: 2^-26); taking x
/// itself keeps the sign of -0.0 and leaves subnormals untouched.
const TINY: f64 = 1.4901161193847656e-8; // 2^-26

/// k_sin.c: sin x ~ x + S1 x^3 + ... + S6 x^13 on [-pi/4, pi/4] (error < 2^-58).
const S1: f64 = -1.66666666666666324348e-01; // 0xBFC55555_55555549
const S2: f64 = 8.33333333332248946124e-03; // 0x3F811111_1110F8A6
const S3: f64 = -1.98412698298579493134e-04; // 0xBF2A01A0_19C161D5
const S4: f64 = 2.75573137070700676789e-06; // 0x3EC71DE3_57B1FE7D
const S5: f64 = -2.50507602534068634195e-08; // 0xBE5AE5E6_8A2B9CEB
const S6: f64 = 1.58969099521155010221e-10; // 0x3DE5D93A_5ACFD57C

/// k_cos.c: cos x ~ 1 - x^2/2 + C1 x^4 + ... + C6 x^14 on [-pi/4, pi/4] (error < 2^-58).
const C1: f64 = 4.16666666666666019037e-02; // 0x3FA55555_5555554C
const C2: f64 = -1.38888888888741095749e-03; // 0xBF56C16C_16C15177
const C3: f64 = 2.48015872894767294178e-05; // 0x3EFA01A0_19CB1590
const C4: f64 = -2.75573143513906633035e-07; // 0xBE927E4F_809C52AD
const C5: f64 = 2.08757232129817482790e-09; // 0x3E21EE9E_BDB4B1C4
const C6: f64 = -1.13596475577881948265e-11; // 0xBDA8FAE9_BE8838D4

/// sin x, within 1 ulp, the same bits at every width and in both builds (T-eq. 56).
#[inline(always)]
pub fn sin<L: Lane>(x: L) -> L {
    let y = reduce(x);
    // Quadrant n mod 4 as m in {-2, ..., 2}: 0 -> s, 1 -> c, 2 -> -s, 3 -> -c.
    let v = kernel(y.m.abs().eq(L::splat(1.0)), y.hi, y.lo);
    let negative = y.m.lt(L::splat(-0.5)) | y.m.gt(L::splat(1.5));
    let v = L::select(negative, -v, v);
    let v = L::select(x.abs().lt(L::splat(TINY)), x, v);
    outside(x, v, libm::sin)
}

/// cos x, within 1 ulp, the same bits at every width and in both builds (T-eq. 56).
#[inline(always)]
pub fn cos<L: Lane>(x: L) -> L {
    let y = reduce(x);
    // 0 -> c, 1 -> -s, 2 -> -c, 3 -> s.
    let v = kernel(!y.m.abs().eq(L::splat(1.0)), y.hi, y.lo);
    let negative = y.m.gt(L::splat(0.5)) | y.m.lt(L::splat(-1.5));
    let v = L::select(negative, -v, v);
    outside(x, v, libm::cos)
}

/// (sin x, cos x) with one reduction and both kernels: the bits of [`sin`] and [`cos`] (the same
/// operations, shared), for a caller that needs both of one angle (T-eq. 56).
#[inline(always)]
pub fn sin_cos<L: Lane>(x: L) -> (L, L) {
    let y = reduce(x);
    let (s, c) = (sin_kernel(y.hi, y.lo), cos_kernel(y.hi, y.lo));
    // Quadrant 0: (s, c), 1: (c, -s), 2: (-s, -c), 3: (-c, s); m = n mod 4 in {-2, ..., 2}.
    let odd = y.m.abs().eq(L::splat(1.0));
    let (sin, cos) = (L::select(odd, c, s), L::select(odd, s, c));
    let sin = L::select(y.m.lt(L::splat(-0.5)) | y.m.gt(L::splat(1.5)), -sin, sin);
    let cos = L::select(y.m.gt(L::splat(0.5)) | y.m.lt(L::splat(-1.5)), -cos, cos);
    let sin = L::select(x.abs().lt(L::splat(TINY)), x, sin);
    (outside(x, sin, libm::sin), outside(x, cos, libm::cos))
}

/// cos(hi + lo) where `use_cos`, else sin(hi + lo). Each lane gets the kernel it needs; when
/// all lanes need the same one (always, for one run), only that one is evaluated.
#[inline(always)]
fn kernel<L: Lane>(use_cos: L::Mask, hi: L, lo: L) -> L {
    if L::all(use_cos) {
        cos_kernel(hi, lo)
    } else if !L::any(use_cos) {
        sin_kernel(hi, lo)
    } else {
        L::select(use_cos, cos_kernel(hi, lo), sin_kernel(hi, lo))
    }
}

/// The lanes the reduction does not cover (|x| >= [`REDUCTION_LIMIT`], inf, NaN) through the
/// scalar `f`; a branch taken only when some lane is there, so the common path stays straight.
#[inline(always)]
fn outside<L: Lane>(x: L, v: L, f: fn(f64) -> f64) -> L {
    let inside = x.abs().lt(L::splat(REDUCTION_LIMIT));
    if L::all(inside) {
        v
    } else {
        L::select(inside, v, x.map(f))
    }
}

/// x = n pi/2 + (hi + lo), |hi + lo| <= ~pi/4, and m = n mod 4 in {-2, ..., 2} (T-eq. 54).
struct Reduced<L> {
    hi: L,
    lo: L,
    m: L,
}

#[inline(always)]
fn reduce<L: Lane>(x: L) -> Reduced<L> {
    let toint = L::splat(TOINT);
    let n = (x * L::splat(INVPIO2) + toint) - toint;
    // Exact: n * PIO2_1 has at most 53 bits, and x is within a factor 2 of it (Sterbenz).
    let r = x - n * L::splat(PIO2_1);
    // One more part of pi/2 is enough (85 bits, e_rem_pio2.c's first round) unless x is close
    // to a multiple of pi/2: then, lane by lane, the full three-part reduction.
    let w = n * L::splat(PIO2_1T);
    let hi = r - w;
    let lo = (r - hi) - w;
    let close = (hi.abs() * L::splat(CLOSE)).lt(x.abs());
    let (hi, lo) = if L::any(close) {
        let (hi3, lo3) = three_parts(r, n);
        (L::select(close, hi3, hi), L::select(close, lo3, lo))
    } else {
        (hi, lo)
    };
    let m = n - L::splat(4.0) * ((n * L::splat(0.25) + toint) - toint);
    Reduced { hi, lo, m }
}

/// r - n (PIO2_2 + PIO2_3 + PIO2_3T) as hi + lo, the differences carried exactly (TwoSum):
/// good to far below an ulp of any reduced argument of |x| < 2^20 pi/2 (e_rem_pio2.c's
/// third round covers the closest double to a multiple of pi/2 there).
#[inline(always)]
fn three_parts<L: Lane>(r: L, n: L) -> (L, L) {
    let (s, e2) = two_sum(r, -(n * L::splat(PIO2_2)));
    let (s, e3) = two_sum(s, -(n * L::splat(PIO2_3)));
    let tail = (e2 + e3) - n * L::splat(PIO2_3T);
    let hi = s + tail;
    (hi, (s - hi) + tail)
}

/// a + b = s + e exactly (Knuth's TwoSum: any magnitudes, round to nearest).
#[inline(always)]
pub(crate) fn two_sum<L: Lane>(a: L, b: L) -> (L, L) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// k_sin.c's __kernel_sin(x, y, 1): sin(x + y) for |x| <= ~pi/4, y the tail of x (T-eq. 55).
#[inline(always)]
fn sin_kernel<L: Lane>(x: L, y: L) -> L {
    let z = x * x;
    let w = z * z;
    let r = L::splat(S2) + z * (L::splat(S3) + z * L::splat(S4)) + z * w * (L::splat(S5) + z * L::splat(S6));
    let v = z * x;
    x - ((z * (L::splat(0.5) * y - v * r) - y) - v * L::splat(S1))
}

/// k_cos.c's __kernel_cos(x, y): cos(x + y) for |x| <= ~pi/4 (T-eq. 55).
#[inline(always)]
fn cos_kernel<L: Lane>(x: L, y: L) -> L {
    let z = x * x;
    let w = z * z;
    let r = z * (L::splat(C1) + z * (L::splat(C2) + z * L::splat(C3)))
        + w * w * (L::splat(C4) + z * (L::splat(C5) + z * L::splat(C6)));
    let hz = L::splat(0.5) * z;
    let w = L::splat(1.0) - hz;
    w + (((L::splat(1.0) - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lane::Wide;

    /// The constants are the published bit patterns (the decimal literals round to them).
    #[test]
    fn constants_are_the_published_bits() {
        let published = [
            (INVPIO2, 0x3FE45F306DC9C883),
            (PIO2_1, 0x3FF921FB54400000),
            (PIO2_1T, 0x3DD0B4611A626331),
            (PIO2_2, 0x3DD0B4611A600000),
            (PIO2_3, 0x3BA3198A2E000000),
            (PIO2_3T, 0x397B839A252049C1),
            (REDUCTION_LIMIT, 0x413921FB00000000),
            (S1, 0xBFC5555555555549),
            (S2, 0x3F8111111110F8A6),
            (S3, 0xBF2A01A019C161D5),
            (S4, 0x3EC71DE357B1FE7D),
            (S5, 0xBE5AE5E68A2B9CEB),
            (S6, 0x3DE5D93A5ACFD57C),
            (C1, 0x3FA555555555554C),
            (C2, 0xBF56C16C16C15177),
            (C3, 0x3EFA01A019CB1590),
            (C4, 0xBE927E4F809C52AD),
            (C5, 0x3E21EE9EBDB4B1C4),
            (C6, 0xBDA8FAE9BE8838D4),
        ];
        for (value, bits) in published {
            assert_eq!(value.to_bits(), bits, "{value:e}");
        }
        assert_eq!(TINY, 2f64.powi(-26));
        assert_eq!(INVPIO2.to_bits(), core::f64::consts::FRAC_2_PI.to_bits());
    }

    #[test]
    fn sin_cos_is_sin_and_cos_bit_for_bit() {
        for x in arguments() {
            let (s, c) = sin_cos(x);
            assert_eq!((s.to_bits(), c.to_bits()), (sin(x).to_bits(), cos(x).to_bits()), "{x:e}");
            let (s, c) = sin_cos(Wide([x, 0.3, -2.0, 1e7, x, 4.0, -0.0, 1.0]));
            assert_eq!((s.0[0].to_bits(), c.0[4].to_bits()), (sin(x).to_bits(), cos(x).to_bits()), "{x:e}");
        }
    }

    /// Arguments of every kind: small, near multiples of pi/2, the loop's, huge, special.
    fn arguments() -> Vec<f64> {
        let mut xs = vec![0.0, -0.0, 5e-324, -5e-324, 2.2e-308, 1e-10, TINY, -TINY, 0.5, 1.0];
        xs.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN, f64::MAX, f64::MIN, 1e300, -1e22]);
        xs.extend([REDUCTION_LIMIT, -REDUCTION_LIMIT, REDUCTION_LIMIT * (1.0 - f64::EPSILON), 1e6, 6381956970095103.0 * 2f64.powi(797)]);
        for k in 1..200 {
            let near = k as f64 * core::f64::consts::FRAC_PI_2;
            xs.extend([near, f64::from_bits(near.to_bits() + 1), f64::from_bits(near.to_bits() - 1), -near]);
        }
        let mut u = 0x9E3779B97F4A7C15u64;
        for i in 0..20_000 {
            u = u.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let unit = (u >> 11) as f64 / (1u64 << 53) as f64;
            let scale = [1.0, 10.0, 1e3, 1e6, 2e6, 1e15][i % 6];
            xs.push((2.0 * unit - 1.0) * scale);
        }
        xs
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits()
    }

    fn every_lane_is_the_scalar<const N: usize>() {
        let xs = arguments();
        for chunk in xs.chunks(N) {
            let wide = Wide::<N>::from_fn(|i| chunk[i % chunk.len()]);
            let (s, c) = (sin(wide), cos(wide));
            for i in 0..N {
                let x = wide.lane(i);
                assert!(same(s.lane(i), sin(x)), "sin lane {i} of {N} at {x:e}");
                assert!(same(c.lane(i), cos(x)), "cos lane {i} of {N} at {x:e}");
            }
        }
    }

    #[test]
    fn every_lane_of_a_wide_is_the_scalar_function_bit_for_bit() {
        every_lane_is_the_scalar::<4>();
        every_lane_is_the_scalar::<8>();
    }

    /// Against libm (which errs by < 1 ulp): at most 2 ulps apart, and exactly libm outside
    /// the reduction. The 1-ulp bound against the exact value is tests/test_elementary.py's.
    #[test]
    fn within_two_ulps_of_libm_and_libm_itself_outside_the_reduction() {
        for x in arguments() {
            for (ours, theirs, name) in [(sin(x), libm::sin(x), "sin"), (cos(x), libm::cos(x), "cos")] {
                if !(x.abs() < REDUCTION_LIMIT) {
                    assert!(same(ours, theirs) || (ours.is_nan() && theirs.is_nan()), "{name}({x:e})");
                } else {
                    let ulps = (ours.to_bits() as i64 - theirs.to_bits() as i64).abs();
                    assert!(ulps <= 2 || ours == theirs, "{name}({x:e}) = {ours:e}, libm {theirs:e}");
                }
            }
        }
    }

    #[test]
    fn special_values_are_libms() {
        assert!(same(sin(-0.0), -0.0) && same(sin(0.0), 0.0));
        assert!(same(sin(-5e-324), -5e-324) && same(sin(2.2e-308), 2.2e-308));
        assert_eq!(cos(-0.0), 1.0);
        assert_eq!(cos(5e-324), 1.0);
        for x in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            assert!(sin(x).is_nan() && cos(x).is_nan());
        }
        assert_eq!(sin(core::f64::consts::FRAC_PI_2), 1.0);
        assert_eq!(cos(core::f64::consts::PI), -1.0);
    }
}
