//! IDA-PBC on the motor side (eqs. 12-27): the nominal input u0 of the reduced motor
//! B0 th'' + tau = u0.
//!
//! Two laws:
//! - `Paper`: eq. 27 as printed, u0 = K_d th' + K_p' (th - th_d) + K_f (th - q).
//! - `Matched`: eq. 17 worked out with J_d, R_d of eq. 26 (R_d(2,2) = M^-1 D M^-1, erratum E3)
//!   and H_d of eqs. 24-25 (T-eq. 15):
//!   u0 = (D - r4 B0^2) th' - 2 D q' - (1 + 2 r5 B0) K_p (th - th_d) - 2 r5 B0 K (th - q).
//!   Only r5 = 0 keeps R_d positive semidefinite (erratum E4).

use crate::error::{finite, non_negative, positive, ConfigError};
use crate::lane::Lane;
use crate::plant::{PlantParams, States};

/// The motor law and its gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MotorLaw<L = f64> {
    /// Eq. 27 as printed; the paper uses K_p' = -10 N m/rad, K_d = -5 N m s/rad, K_f = -5 N m/rad.
    Paper { kp_prime: L, kd: L, kf: L },
    /// Eq. 17 with eq. 26 corrected: K_p > 0 [N m/rad] (eq. 25), r4 >= 0, r5 >= 0 (eq. 26).
    Matched { kp: L, r4: L, r5: L },
}

/// The IDA-PBC block (stateless: u0 depends on the current state and th_d only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdaPbc<L = f64> {
    law: MotorLaw<L>,
    b0: L,
    d: L,
    k: L,
}

impl IdaPbc {
    pub fn new(law: MotorLaw, b0: f64, model: &PlantParams) -> Result<Self, ConfigError> {
        match law {
            MotorLaw::Paper { kp_prime, kd, kf } => {
                finite("controller.idapbc.Kp_prime", kp_prime)?;
                finite("controller.idapbc.Kd", kd)?;
                finite("controller.idapbc.Kf", kf)?;
            }
            MotorLaw::Matched { kp, r4, r5 } => {
                positive("controller.idapbc.Kp", kp)?;
                non_negative("controller.idapbc.r4", r4)?;
                non_negative("controller.idapbc.r5", r5)?;
            }
        }
        Ok(IdaPbc { law, b0, d: model.d, k: model.k })
    }
}

impl<L: Lane> IdaPbc<L> {
    /// The laws of `lane(0)`, `lane(1)`, ... (all of one kind) side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a IdaPbc + Copy) -> Self {
        let gains = |pick: fn(&MotorLaw) -> [f64; 3]| -> [L; 3] {
            core::array::from_fn(|g| L::from_fn(|i| pick(&lane(i).law)[g]))
        };
        let law = match lane(0).law {
            MotorLaw::Paper { .. } => {
                let [kp_prime, kd, kf] = gains(|law| match *law {
                    MotorLaw::Paper { kp_prime, kd, kf } => [kp_prime, kd, kf],
                    MotorLaw::Matched { .. } => [f64::NAN; 3],
                });
                MotorLaw::Paper { kp_prime, kd, kf }
            }
            MotorLaw::Matched { .. } => {
                let [kp, r4, r5] = gains(|law| match *law {
                    MotorLaw::Matched { kp, r4, r5 } => [kp, r4, r5],
                    MotorLaw::Paper { .. } => [f64::NAN; 3],
                });
                MotorLaw::Matched { kp, r4, r5 }
            }
        };
        IdaPbc { law, b0: L::from_fn(|i| lane(i).b0), d: L::from_fn(|i| lane(i).d), k: L::from_fn(|i| lane(i).k) }
    }

    pub fn law(&self) -> MotorLaw<L> {
        self.law
    }

    /// Whether this is eq. 27 as printed (else the matched law).
    pub fn is_paper_law(&self) -> bool {
        matches!(self.law, MotorLaw::Paper { .. })
    }

    /// du0/dth_d: both laws are affine in th_d, so the reference that yields an applied u0 is
    /// th_d + (u0_applied - u0)/this (T-eq. 49); -K_p' for eq. 27, (1 + 2 r5 B0) K_p for T-eq. 15.
    pub fn reference_gain(&self) -> L {
        match self.law {
            MotorLaw::Paper { kp_prime, .. } => -kp_prime,
            MotorLaw::Matched { kp, r5, .. } => (L::splat(1.0) + L::splat(2.0) * r5 * self.b0) * kp,
        }
    }

    /// Nominal input u0 for motor reference `th_d` and measured state `x = (q, q', th, th')`.
    #[inline(always)]
    pub fn step(&self, th_d: L, x: &States<L>) -> L {
        let [q, dq, th, dth] = *x;
        let (one, two) = (L::splat(1.0), L::splat(2.0));
        match self.law {
            MotorLaw::Paper { kp_prime, kd, kf } => kd * dth + kp_prime * (th - th_d) + kf * (th - q),
            MotorLaw::Matched { kp, r4, r5 } => {
                (self.d - r4 * self.b0 * self.b0) * dth - two * self.d * dq
                    - (one + two * r5 * self.b0) * kp * (th - th_d)
                    - two * r5 * self.b0 * self.k * (th - q)
            }
        }
    }
}
