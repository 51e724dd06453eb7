//! The sines and cosines of up to eight angles at once (a chain's joints, T-eq. 77), in the
//! widest vector registers the processor has: one AVX-512 register, two AVX ones, or the
//! portable [`Wide`], chosen at run time ([`Isa`](super::Isa)). Every lane of each is the scalar
//! [`sin_cos`] (the module docs of [`super`]), so the choice changes the time, never the bits.
//!
//! Why not leave it to [`Wide`]: at the default x86-64 target a `Wide<8>` is eight scalar
//! evaluations, and in the articulated-body algorithm they were about a sixth of its time
//! (docs/performance.md).

use super::{isa_dispatch, sin_cos, Wide};

isa_dispatch! {
    /// (sin x, cos x) lane by lane, the bits of [`sin_cos`] of each lane alone, in the registers
    /// of `isa` (the processor's, found once by [`Isa::detect`](super::Isa::detect) and kept by
    /// the caller): one AVX-512 register, two AVX ones, or the portable [`Wide`].
    #[inline]
    pub(crate) fn sin_cos_8(x: Wide<8>) -> (Wide<8>, Wide<8>);
    // Inlined where the caller is compiled for the same instructions (the ABA's compilations).
    compiled #[inline];
    avx512 => through::<super::x86::F64x8>(x);
    avx2 => through::<super::Pair<super::x86::F64x4>>(x);
    portable => sin_cos(x);
}

/// [`sin_cos`] of the eight lanes of `x` as lanes of `L` (eight wide).
#[cfg(all(target_arch = "x86_64", feature = "std"))]
#[inline(always)]
fn through<L: super::Lane>(x: Wide<8>) -> (Wide<8>, Wide<8>) {
    let (sin, cos) = sin_cos(L::from_fn(|i| x.0[i]));
    (Wide(core::array::from_fn(|i| sin.lane(i))), Wide(core::array::from_fn(|i| cos.lane(i))))
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::lane::Isa;

    /// One way to the eight sines and cosines.
    type Path = fn(Wide<8>) -> (Wide<8>, Wide<8>);

    /// Every lane is the scalar sine and cosine, bit for bit, on each path the processor has:
    /// arguments in every quadrant, tiny ones, huge ones (the path outside the reduction),
    /// signed zeros and NaN.
    #[test]
    fn each_lane_is_the_scalar_sin_cos_bit_for_bit() {
        let mut paths: Vec<(&str, Path)> = vec![("portable", |x| sin_cos_8(Isa::Portable, x))];
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                paths.push(("avx512", |x| sin_cos_8(Isa::Avx512, x)));
            }
            if std::is_x86_feature_detected!("avx2") {
                paths.push(("avx2", |x| sin_cos_8(Isa::Avx2, x)));
            }
        }
        let arguments = [0.3, -2.0, 1e7, 4.0, -0.0, 1.0, 1e-300, f64::NAN, 3.0, -1e300, core::f64::consts::FRAC_PI_2, -7.5, 0.0, 2.5, -3.2, 100.0];
        for (name, path) in paths {
            for offset in 0..arguments.len() {
                let x = Wide(core::array::from_fn(|i| arguments[(i + offset) % arguments.len()]));
                let (sin, cos) = path(x);
                for i in 0..8 {
                    let (s, c) = sin_cos(x.0[i]);
                    assert_eq!((sin.0[i].to_bits(), cos.0[i].to_bits()), (s.to_bits(), c.to_bits()), "{name}, lane {i}: {:e}", x.0[i]);
                }
            }
        }
    }
}
