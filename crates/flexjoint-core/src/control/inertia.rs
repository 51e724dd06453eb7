//! Motor inertia reduction (eq. 2): tau_m = B B0^-1 u + (1 - B B0^-1) tau.
//!
//! Applied to the physical motor B th'' + tau = tau_m + tau_f it gives the reduced motor
//! B0 th'' + tau = u + (B0/B) tau_f (eq. 3 with erratum E6: the friction arrives scaled).

use crate::error::{positive, ConfigError};
use crate::lane::Lane;

/// Parameters of the inertia reduction: the ratio B/B0 of the nominal to the desired inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaReduction<L = f64> {
    ratio: L,
}

impl InertiaReduction {
    /// `b` is the nominal motor inertia B of the controller's model, `b0` the desired one.
    pub fn new(b: f64, b0: f64) -> Result<Self, ConfigError> {
        let b0 = positive("controller.B0", b0)?;
        Ok(InertiaReduction { ratio: b / b0 })
    }
}

impl<L: Lane> InertiaReduction<L> {
    /// The reductions of `lane(0)`, `lane(1)`, ... side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a InertiaReduction) -> Self {
        InertiaReduction { ratio: L::from_fn(|i| lane(i).ratio) }
    }

    /// Motor torque for the reduced-motor input `u` and the joint torque `tau` (eq. 2).
    #[inline(always)]
    pub fn step(&self, u: L, tau: L) -> L {
        self.ratio * u + (L::splat(1.0) - self.ratio) * tau
    }

    /// The reduced-motor input u that eq. 2 turns into the motor torque `tau_m` (its inverse).
    #[inline(always)]
    pub fn input_for(&self, tau_m: L, tau: L) -> L {
        (tau_m - (L::splat(1.0) - self.ratio) * tau) / self.ratio
    }
}
