//! Motor friction, acting as (part of) the matched torque tau_f of eq. 1 (T-eq. 43):
//! tau_fric = -(b_v th' + F_c tanh(th'/v_s)), viscous plus Coulomb smoothed over the speed v_s.

use crate::error::{non_negative, positive, ConfigError};

/// Friction torque on the motor as a function of its speed.
pub trait MotorFriction {
    fn torque(&self, dth: f64) -> f64;

    /// The matched torque with the friction added: tau_f + torque(dth).
    #[inline(always)]
    fn added_to(&self, tau_f: f64, dth: f64) -> f64 {
        tau_f + self.torque(dth)
    }
}

/// No friction (the paper's plant).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoFriction;

impl MotorFriction for NoFriction {
    #[inline(always)]
    fn torque(&self, _dth: f64) -> f64 {
        0.0
    }

    /// tau_f itself: nothing is added (not even 0.0, which would turn -0.0 into +0.0).
    #[inline(always)]
    fn added_to(&self, tau_f: f64, _dth: f64) -> f64 {
        tau_f
    }
}

/// Viscous plus smoothed Coulomb friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Viscous coefficient b_v [N m s/rad].
    pub viscous: f64,
    /// Coulomb level F_c [N m].
    pub coulomb: f64,
    /// Smoothing speed v_s [rad/s]: tanh reaches 0.76 F_c at th' = v_s.
    pub speed: f64,
}

impl Friction {
    pub fn new(viscous: f64, coulomb: f64, speed: f64) -> Result<Self, ConfigError> {
        Ok(Friction {
            viscous: non_negative("friction.viscous", viscous)?,
            coulomb: non_negative("friction.coulomb", coulomb)?,
            speed: positive("friction.speed", speed)?,
        })
    }
}

impl MotorFriction for Friction {
    #[inline(always)]
    fn torque(&self, dth: f64) -> f64 {
        -(self.viscous * dth + self.coulomb * crate::math::tanh(dth / self.speed))
    }
}
