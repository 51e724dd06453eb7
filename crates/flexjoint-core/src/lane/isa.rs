//! The vector instructions the processor has, checked once at run time: AVX-512F, AVX2, or
//! neither (then the lanes are plain arrays). The batch's kernels, the chain's ABA and its
//! sines choose their code by it, in this order of preference, through [`isa_dispatch`]. Every
//! choice computes the scalar operations lane by lane (the module docs of [`super`]), so it
//! changes the time, never the bits.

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

/// Defines `fn $name(isa: Isa, args..) -> ret`, which runs the body given for `isa`, compiled
/// with that instruction set enabled. `#[target_feature]` needs one function per set, so each
/// body becomes its own inner function (`$name::avx512`, `$name::avx2`, `$name::portable` in
/// symbol names), with the attributes after `compiled` (for instance `#[inline(never)]`). The
/// inner functions are safe, so their bodies are checked as safe code; only their calls are
/// `unsafe`, and the match on `isa` that makes them sound is written only here. Off x86-64 or
/// without `std`, only the portable body is compiled.
macro_rules! isa_dispatch {
    (
        $(#[$attr:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty;
        compiled $(#[$each:meta])*;
        avx512 => $avx512:expr;
        avx2 => $avx2:expr;
        portable => $portable:expr;
    ) => {
        $(#[$attr])*
        $vis fn $name(isa: $crate::lane::Isa, $($arg: $ty),*) -> $ret {
            #[cfg(all(target_arch = "x86_64", feature = "std"))]
            #[target_feature(enable = "avx512f")]
            $(#[$each])*
            fn avx512($($arg: $ty),*) -> $ret {
                $avx512
            }
            #[cfg(all(target_arch = "x86_64", feature = "std"))]
            #[target_feature(enable = "avx2")]
            $(#[$each])*
            fn avx2($($arg: $ty),*) -> $ret {
                $avx2
            }
            $(#[$each])*
            fn portable($($arg: $ty),*) -> $ret {
                $portable
            }
            match isa {
                #[cfg(all(target_arch = "x86_64", feature = "std"))]
                // SAFETY: an `Isa::Avx512` exists only where the processor has AVX-512F.
                $crate::lane::Isa::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(all(target_arch = "x86_64", feature = "std"))]
                // SAFETY: an `Isa::Avx2` exists only where the processor has AVX2.
                $crate::lane::Isa::Avx2 => unsafe { avx2($($arg),*) },
                _ => portable($($arg),*),
            }
        }
    };
}
pub(crate) use isa_dispatch;
