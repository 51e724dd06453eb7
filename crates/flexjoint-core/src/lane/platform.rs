//! Elementary functions lane by lane through `crate::math` (the platform's functions).

use super::Lane;

#[inline(always)]
pub fn sin<L: Lane>(x: L) -> L {
    x.map(crate::math::sin)
}

#[inline(always)]
pub fn cos<L: Lane>(x: L) -> L {
    x.map(crate::math::cos)
}

#[inline(always)]
pub fn tanh<L: Lane>(x: L) -> L {
    x.map(crate::math::tanh)
}
