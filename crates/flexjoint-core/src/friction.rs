//! Motor friction, acting as (part of) the matched torque tau_f of eq. 1 (T-eq. 43):
//! tau_fric = -(b_v th' + F_c tanh(th'/v_s)), viscous plus Coulomb smoothed over the speed v_s.

use crate::error::{non_negative, positive, ConfigError};
use crate::lane::{tanh, Lane};

/// Friction torque on the motor as a function of its speed (one run, or lanes of runs).
pub trait MotorFriction<L: Lane = f64> {
    fn torque(&self, dth: L) -> L;

    /// The matched torque with the friction added: tau_f + torque(dth).
    #[inline(always)]
    fn added_to(&self, tau_f: L, dth: L) -> L {
        tau_f + self.torque(dth)
    }
}

/// No friction (the paper's plant).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoFriction;

impl<L: Lane> MotorFriction<L> for NoFriction {
    #[inline(always)]
    fn torque(&self, _dth: L) -> L {
        L::splat(0.0)
    }

    /// tau_f itself: nothing is added (not even 0.0, which would turn -0.0 into +0.0).
    #[inline(always)]
    fn added_to(&self, tau_f: L, _dth: L) -> L {
        tau_f
    }
}

/// Friction that runs decide at run time: `None` is [`NoFriction`], bit for bit. The batch's
/// kernels take this, so that one compilation serves runs with and without friction.
impl<L: Lane, F: MotorFriction<L>> MotorFriction<L> for Option<F> {
    #[inline(always)]
    fn torque(&self, dth: L) -> L {
        match self {
            Some(friction) => friction.torque(dth),
            None => NoFriction.torque(dth),
        }
    }

    #[inline(always)]
    fn added_to(&self, tau_f: L, dth: L) -> L {
        match self {
            Some(friction) => friction.added_to(tau_f, dth),
            None => NoFriction.added_to(tau_f, dth),
        }
    }
}

/// Viscous plus smoothed Coulomb friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction<L = f64> {
    /// Viscous coefficient b_v [N m s/rad].
    pub viscous: L,
    /// Coulomb level F_c [N m].
    pub coulomb: L,
    /// Smoothing speed v_s [rad/s]: tanh reaches 0.76 F_c at th' = v_s.
    pub speed: L,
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

impl<L: Lane> Friction<L> {
    /// The friction of `lane(0)`, `lane(1)`, ... side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a Friction) -> Self {
        Friction {
            viscous: L::from_fn(|i| lane(i).viscous),
            coulomb: L::from_fn(|i| lane(i).coulomb),
            speed: L::from_fn(|i| lane(i).speed),
        }
    }
}

impl<L: Lane> MotorFriction<L> for Friction<L> {
    #[inline(always)]
    fn torque(&self, dth: L) -> L {
        -(self.viscous * dth + self.coulomb * tanh(dth / self.speed))
    }
}
