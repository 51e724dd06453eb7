//! Actuator saturation |tau_m| <= tau_max (T-eq. 44). The controller clamps its own command, so
//! it knows what the motor really applies and can feed that to the ISMC's nominal model.

use crate::error::{positive, ConfigError};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation {
    tau_max: f64,
}

impl Saturation {
    pub fn new(tau_max: f64) -> Result<Self, ConfigError> {
        Ok(Saturation { tau_max: positive("actuator.tau_max", tau_max)? })
    }

    /// The torque the actuator applies for the command `tau_m`.
    #[inline(always)]
    pub fn step(&self, tau_m: f64) -> f64 {
        tau_m.clamp(-self.tau_max, self.tau_max)
    }
}
