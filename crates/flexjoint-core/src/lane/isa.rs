//! The vector instructions the processor has, checked once at run time: AVX-512F, AVX2, or
//! neither (then the lanes are plain arrays). The batch's kernels and the ABA's sines choose
//! their code by it, in this order of preference. Every choice computes the scalar operations
//! lane by lane (the module docs of [`super`]), so it changes the time, never the bits.

/// Where a value of this type exists, the processor has its instructions: it is made only by
/// [`Isa::detect`] (and, in tests, after the same check), so code that takes one may call the
/// `#[target_feature]` functions of its variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
// Without x86-64 and std, only `Portable` is ever made; the other variants stay, unused.
#[cfg_attr(not(all(target_arch = "x86_64", feature = "std")), allow(dead_code))]
pub(crate) enum Isa {
    Avx512,
    Avx2,
    Portable,
}

impl Isa {
    /// The widest of AVX-512F and AVX2 this processor has; `Portable` without either, off
    /// x86-64, and without `std` (which has the check).
    pub(crate) fn detect() -> Isa {
        #[cfg(all(target_arch = "x86_64", feature = "std"))]
        {
            if std::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }
}
