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
use crate::lane::Lane;

/// The rate limit of the realisable reference (its state is a [`ReferenceState`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConditionedReference<L = f64> {
    /// Largest step of q_r toward q_d per period [rad] (rate x Ts).
    max_step: L,
}

/// The realisable reference q_r of a run (or of lanes of runs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceState<L: Lane = f64> {
    q_r: L,
    /// Since the last clip, until q_r has caught up with q_d.
    catching_up: L::Mask,
}

impl<L: Lane> Default for ReferenceState<L> {
    fn default() -> Self {
        ReferenceState { q_r: L::splat(0.0), catching_up: L::mask_splat(false) }
    }
}

impl ConditionedReference {
    /// `rate` [rad/s]: how fast q_r may approach q_d after a clip.
    pub fn new(rate: f64, ts: f64) -> Result<Self, ConfigError> {
        let rate = positive("actuator.reference_rate", rate)?;
        Ok(ConditionedReference { max_step: rate * ts })
    }
}

impl<L: Lane> ConditionedReference<L> {
    /// The rate limits of `lane(0)`, `lane(1)`, ... side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a ConditionedReference) -> Self {
        ConditionedReference { max_step: L::from_fn(|i| lane(i).max_step) }
    }

    /// The reference (q_r, q_r') of this period for the requested (q_d, q_d').
    #[inline(always)]
    pub fn reference(&self, state: &mut ReferenceState<L>, q_d: L, dq_d: L) -> (L, L) {
        if !L::any(state.catching_up) {
            return (q_d, dq_d);
        }
        let gap = q_d - state.q_r;
        // Lanes still catching up step toward q_d; the others (caught up now, or not catching
        // up) take q_d itself.
        let stepping = state.catching_up & !gap.abs().le(self.max_step);
        state.catching_up = stepping;
        // Catching up: the link law's derivative term damps the approach (q_r' taken as 0, so
        // the rate limit's corners do not kick the motor reference).
        (L::select(stepping, state.q_r + self.max_step.copysign(gap), q_d), L::select(stepping, L::splat(0.0), dq_d))
    }

    /// Records the reference this period used: `q_r` where the applied torque was not clipped,
    /// `realised` (the reference the applied torque realises) where it was.
    #[inline(always)]
    pub fn record(&self, state: &mut ReferenceState<L>, clipped: L::Mask, q_r: L, realised: L) {
        state.q_r = L::select(clipped, realised, q_r);
        state.catching_up = state.catching_up | clipped;
    }

    /// Records the reference used in a period that did not clip in any lane.
    #[inline(always)]
    pub fn unclipped(&self, state: &mut ReferenceState<L>, q_r: L) {
        state.q_r = q_r;
    }
}
