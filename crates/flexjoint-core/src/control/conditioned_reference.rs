//! The link reference under an actuator limit: conditioning by the realisable reference
//! (Hanus et al., T-eq. 50).
//!
//! The link law (T-eq. 6) is static, so it has no state to wind up; what goes wrong under a
//! torque limit is the reference itself. A step asks the stiff motor loop for far more torque
//! than the actuator has, the motor then lags its reference by a growing margin, and the link
//! loop, which relies on the motor following th_d, falls into a limit cycle. This block keeps
//! the reference the loop actually works with, q_r, realisable: whenever the actuator clips,
//! q_r is reset to the reference that would have produced the applied torque, and from there
//! it moves toward the requested q_d by at most `rate` Ts per period. Once it has caught up,
//! and until the next clip, it is q_d itself (with q_d'), however fast q_d moves, and the loop
//! is the unlimited one.

use crate::error::{positive, ConfigError};

/// The realisable reference q_r and its rate limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConditionedReference {
    /// Largest step of q_r toward q_d per period [rad] (rate x Ts).
    max_step: f64,
    q_r: f64,
    /// Since the last clip, until q_r has caught up with q_d.
    catching_up: bool,
}

impl ConditionedReference {
    /// `rate` [rad/s]: how fast q_r may approach q_d after a clip.
    pub fn new(rate: f64, ts: f64) -> Result<Self, ConfigError> {
        let rate = positive("actuator.reference_rate", rate)?;
        Ok(ConditionedReference { max_step: rate * ts, q_r: 0.0, catching_up: false })
    }

    /// Forgets q_r: the next period starts from the requested reference.
    pub fn reset(&mut self) {
        self.catching_up = false;
    }

    /// The reference (q_r, q_r') of this period for the requested (q_d, q_d').
    #[inline(always)]
    pub fn reference(&mut self, q_d: f64, dq_d: f64) -> (f64, f64) {
        if !self.catching_up {
            return (q_d, dq_d);
        }
        let gap = q_d - self.q_r;
        if gap.abs() <= self.max_step {
            self.catching_up = false;
            (q_d, dq_d)
        } else {
            // Catching up: the link law's derivative term damps the approach (q_r' taken as 0,
            // so the rate limit's corners do not kick the motor reference).
            (self.q_r + self.max_step.copysign(gap), 0.0)
        }
    }

    /// Records the reference `q_r` this period's applied torque realises, after a clip.
    #[inline(always)]
    pub fn clipped(&mut self, q_r: f64) {
        self.q_r = q_r;
        self.catching_up = true;
    }

    /// Records the reference used in a period that did not clip.
    #[inline(always)]
    pub fn unclipped(&mut self, q_r: f64) {
        self.q_r = q_r;
    }
}
