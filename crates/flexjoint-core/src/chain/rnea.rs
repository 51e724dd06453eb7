//! Inverse dynamics by the recursive Newton-Euler algorithm (Featherstone 2008, Table 5.1;
//! T-eq. 65): tau = M(q) q'' + C(q, q') q' + g(q), in O(n).

use nalgebra::{Vector3, Vector6};

use super::spatial::{cross_force, cross_motion, join};
use super::{Chain, Joints, MAX_JOINTS};

/// The base's spatial acceleration that stands for gravity: the base accelerating up at -g
/// puts every link under gravity without a gravity term per link.
#[inline(always)]
pub(crate) fn base_acceleration(chain: &Chain) -> Vector6<f64> {
    join(&Vector3::zeros(), &(-chain.gravity))
}

/// tau = M(q) ddq + C(q, dq) dq + g(q) (T-eq. 65): outward, each link's velocity,
/// acceleration and the force it needs; inward, each joint's torque is that force on its
/// axis, and the rest is passed to the link before.
pub fn rnea(chain: &Chain, q: &[f64], dq: &[f64], ddq: &[f64]) -> Joints {
    let x = chain.placements(q);
    let mut force = [Vector6::zeros(); MAX_JOINTS];
    let (mut v, mut a) = (Vector6::zeros(), base_acceleration(chain));
    for (i, joint) in chain.joints().iter().enumerate() {
        let s = joint.subspace();
        let joint_velocity = s * dq[i];
        v = x[i].motion_to_child(&v) + joint_velocity;
        a = x[i].motion_to_child(&a) + s * ddq[i] + cross_motion(&v, &joint_velocity);
        force[i] = joint.inertia * a + cross_force(&v, &(joint.inertia * v));
    }
    let mut tau = [0.0; MAX_JOINTS];
    for i in (0..chain.n()).rev() {
        tau[i] = chain.joints()[i].subspace().dot(&force[i]);
        if i > 0 {
            let passed = x[i].force_to_parent(&force[i]);
            force[i - 1] += passed;
        }
    }
    tau
}

/// The torques that hold the chain at `q` moving at `dq` with no acceleration:
/// C(q, dq) dq + g(q).
pub fn bias(chain: &Chain, q: &[f64], dq: &[f64]) -> Joints {
    rnea(chain, q, dq, &[0.0; MAX_JOINTS])
}

/// The gravity torques g(q).
pub fn gravity(chain: &Chain, q: &[f64]) -> Joints {
    rnea(chain, q, &[0.0; MAX_JOINTS], &[0.0; MAX_JOINTS])
}
