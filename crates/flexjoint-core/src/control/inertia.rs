//! Motor inertia reduction (eq. 2): tau_m = B B0^-1 u + (1 - B B0^-1) tau.
//!
//! Applied to the physical motor B th'' + tau = tau_m + tau_f it gives the reduced motor
//! B0 th'' + tau = u + (B0/B) tau_f (eq. 3 with erratum E6: the friction arrives scaled).

use crate::error::{positive, ConfigError};

/// Parameters of the inertia reduction: the ratio B/B0 of the nominal to the desired inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaReduction {
    ratio: f64,
}

impl InertiaReduction {
    /// `b` is the nominal motor inertia B of the controller's model, `b0` the desired one.
    pub fn new(b: f64, b0: f64) -> Result<Self, ConfigError> {
        let b0 = positive("controller.B0", b0)?;
        Ok(InertiaReduction { ratio: b / b0 })
    }

    /// Motor torque for the reduced-motor input `u` and the joint torque `tau` (eq. 2).
    #[inline(always)]
    pub fn step(&self, u: f64, tau: f64) -> f64 {
        self.ratio * u + (1.0 - self.ratio) * tau
    }

    /// The reduced-motor input u that eq. 2 turns into the motor torque `tau_m` (its inverse).
    #[inline(always)]
    pub fn input_for(&self, tau_m: f64, tau: f64) -> f64 {
        (tau_m - (1.0 - self.ratio) * tau) / self.ratio
    }
}
