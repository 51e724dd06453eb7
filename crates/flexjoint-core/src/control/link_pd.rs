//! PD-type link impedance law, the block C(s) of Fig. 1:
//! th_c = q_d + k_p (q_d - q) + k_d (q_d' - q')  (T-eq. 6).
//!
//! With the DOB making the link behave as G_n(s) = (D s + K)/(M s^2 + D s + K) from th_c to q,
//! the nominal link loop is (M + k_d D) s^2 + (D + k_p D + k_d K) s + K (1 + k_p) with unit DC
//! gain: no steady-state error for a constant q_d (T-eq. 7).

use crate::error::{non_negative, ConfigError};
use crate::lane::Lane;

/// Gains of the link law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkPd<L = f64> {
    /// Proportional gain k_p [rad/rad].
    pub kp: L,
    /// Derivative gain k_d [s].
    pub kd: L,
}

impl LinkPd {
    pub fn new(kp: f64, kd: f64) -> Result<Self, ConfigError> {
        Ok(LinkPd { kp: non_negative("controller.link.kp", kp)?, kd: non_negative("controller.link.kd", kd)? })
    }
}

impl<L: Lane> LinkPd<L> {
    /// The gains of `lane(0)`, `lane(1)`, ... side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a LinkPd) -> Self {
        LinkPd { kp: L::from_fn(|i| lane(i).kp), kd: L::from_fn(|i| lane(i).kd) }
    }

    /// Link command th_c for reference (q_d, q_d') and measured (q, q').
    #[inline(always)]
    pub fn step(&self, q_d: L, dq_d: L, q: L, dq: L) -> L {
        q_d + self.kp * (q_d - q) + self.kd * (dq_d - dq)
    }
}
