//! Actuator saturation |tau_m| <= tau_max (T-eq. 44). The controller clamps its own command, so
//! it knows what the motor really applies and can feed that to the ISMC's nominal model.

use crate::error::{positive, ConfigError};
use crate::lane::Lane;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation<L = f64> {
    tau_max: L,
}

impl Saturation {
    pub fn new(tau_max: f64) -> Result<Self, ConfigError> {
        Ok(Saturation { tau_max: positive("actuator.tau_max", tau_max)? })
    }
}

impl<L: Lane> Saturation<L> {
    /// The limits of `lane(0)`, `lane(1)`, ... side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a Saturation) -> Self {
        Saturation { tau_max: L::from_fn(|i| lane(i).tau_max) }
    }

    /// The torque the actuator applies for the command `tau_m`.
    #[inline(always)]
    pub fn step(&self, tau_m: L) -> L {
        tau_m.clamp(-self.tau_max, self.tau_max)
    }
}
