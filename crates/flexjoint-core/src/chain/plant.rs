//! The flexible-joint plant of eq. 1 in vector form (Spong's reduced model, T-eq. 62) for a
//! [`Chain`], with the joints side by side as the lanes of a [`Lane`]:
//!
//! ```text
//! M(q) q'' + C(q, q') q' + g(q) = tau + tau_ext    (links: the chain's rigid-body dynamics)
//! B th'' + tau = tau_m + tau_f                     (motors, one per joint)
//! tau = K (th - q) + D (th' - q')                   (K, D, B diagonal)
//! ```
//!
//! Lane i is joint i; the lanes past the chain's n joints are padding and stay at rest. Every
//! per-joint block of the loop (controller, disturbances, friction, sensor, metrics) works on
//! the lanes as it does for runs side by side; the chain's dynamics are what couples them.

use super::aba::aba;
use super::crba::crba;
use super::{Chain, ChainError, Joints};
use crate::error::{non_negative, positive};
use crate::lane::Lane;
use crate::plant::{Dynamics, States};

/// The joints' transmissions: stiffness K [N m/rad], damping D [N m s/rad] and motor inertia B
/// reflected to the link side [kg m^2], one each per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transmission {
    pub k: f64,
    pub d: f64,
    pub b: f64,
}

/// A chain with elastic joints, as the integrator evaluates it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainPlant<L = f64> {
    pub chain: Chain,
    /// K of each joint (lanes past n: 0).
    pub k: L,
    /// D of each joint (lanes past n: 0).
    pub d: L,
    /// 1/B of each joint (lanes past n: 0, so padding motors do not move).
    pub inv_b: L,
}

impl<L: Lane> ChainPlant<L> {
    /// The chain with one transmission per joint; K, B > 0, D >= 0. Errors name the joint.
    pub fn new(chain: Chain, transmissions: &[Transmission]) -> Result<Self, ChainError> {
        let n = chain.n();
        if transmissions.len() != n || n > L::WIDTH {
            let allowed = if n > L::WIDTH { "at most the loop's lanes of joints" } else { "one transmission per joint" };
            let error = crate::ConfigError { field: "len", value: transmissions.len() as f64, allowed };
            return Err(ChainError { joint: 0, error });
        }
        for (joint, t) in transmissions.iter().enumerate() {
            let at = |error| ChainError { joint, error };
            positive("K", t.k).map_err(at)?;
            non_negative("D", t.d).map_err(at)?;
            positive("B", t.b).map_err(at)?;
        }
        let lanes = |f: fn(&Transmission) -> f64| L::from_fn(|i| transmissions.get(i).map_or(0.0, f));
        Ok(ChainPlant { chain, k: lanes(|t| t.k), d: lanes(|t| t.d), inv_b: lanes(|t| 1.0 / t.b) })
    }

    /// Total mechanical energy 1/2 q'^T M q' + 1/2 sum B th'^2 + 1/2 sum K (th - q)^2 + V(q):
    /// conserved when D = 0 and no torque acts (T-eq. 68).
    pub fn energy(&self, x: &States<L>) -> f64 {
        let [q, dq, th, dth] = x.map(joints);
        let m = crba(&self.chain, &q);
        let mut energy = self.chain.potential_energy(&q);
        for i in 0..self.chain.n() {
            let row: f64 = (0..self.chain.n()).map(|j| m[i][j] * dq[j]).sum();
            let (k, b) = (self.k.lane(i), 1.0 / self.inv_b.lane(i));
            let spring = th[i] - q[i];
            energy += 0.5 * dq[i] * row + 0.5 * b * dth[i] * dth[i] + 0.5 * k * spring * spring;
        }
        energy
    }
}

/// The lanes of `v` as a chain's array, zeros past them. Lanes past the chain's n joints come
/// along: the algorithms read only the first n entries, and a copy of every lane is one copy
/// of the vector, where a copy of n lanes was a loop (docs/performance.md).
#[inline(always)]
fn joints<L: Lane>(v: L) -> Joints {
    core::array::from_fn(|i| if i < L::WIDTH { v.lane(i) } else { 0.0 })
}

impl<L: Lane> Dynamics<L> for ChainPlant<L> {
    /// x' = (q', M^-1 (tau + tau_ext - C q' - g), th', (tau_m + tau_f - tau)/B) (T-eq. 62), the
    /// link accelerations by the articulated-body algorithm.
    #[inline]
    fn derivative(&self, x: &States<L>, tau_m: L, tau_f: L, tau_ext: L) -> States<L> {
        let tau = self.k * (x[2] - x[0]) + self.d * (x[3] - x[1]);
        let ddq = aba(&self.chain, &joints(x[0]), &joints(x[1]), &joints(tau + tau_ext));
        [x[1], L::from_fn(|i| ddq.get(i).copied().unwrap_or(0.0)), x[3], (tau_m + tau_f - tau) * self.inv_b]
    }
}
