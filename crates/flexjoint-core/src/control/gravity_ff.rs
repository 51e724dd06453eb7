//! Static gravity feed-forward on the motor reference: th_ff = g(q_d)/K = mgl sin(q_d)/K
//! (T-eq. 8), the spring deflection that holds the link still at q_d. Offered to the
//! "ISMC without DOB" baseline, which has no observer to learn the gravity torque.

use crate::lane::{sin, Lane};
use crate::plant::PlantParams;

/// Gravity feed-forward computed from the controller's nominal model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityFeedForward<L = f64> {
    mgl: L,
    k: L,
}

impl<L: Lane> GravityFeedForward<L> {
    pub fn new(model: &PlantParams<L>) -> Self {
        GravityFeedForward { mgl: model.mgl, k: model.k }
    }

    /// Motor-angle offset for the reference q_d.
    #[inline(always)]
    pub fn step(&self, q_d: L) -> L {
        self.mgl * sin(q_d) / self.k
    }
}
