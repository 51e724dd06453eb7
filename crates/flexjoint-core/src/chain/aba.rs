//! Forward dynamics by the articulated-body algorithm (Featherstone 2008, Table 7.1;
//! T-eq. 67): q'' = M(q)^-1 (tau - C(q, q') q' - g(q)) in O(n), without forming M. The
//! articulated inertia passes to the parent by 3x3 blocks ([`Placement::inertia_to_parent`]),
//! and the joint's subspace (axis, 0) is used as the axis alone.
//!
//! [`Placement::inertia_to_parent`]: super::spatial::Placement::inertia_to_parent

use nalgebra::{Matrix6, Vector6};

use super::rnea::base_acceleration;
use super::spatial::{cross_force, cross_motion, top};
use super::{Chain, Joints, MAX_JOINTS};

/// q'' for joint torques `tau` at `(q, dq)` (T-eq. 67): outward, velocities and velocity-product
/// accelerations; inward, each link's articulated inertia and bias force (the link with
/// everything beyond it, as it feels through its joint); outward again, the accelerations.
/// Never inlined: the loop evaluates it at four RK4 stages, and four inlined copies of its
/// unrolled 6x6 products made one function that took the compiler many minutes, for a call
/// that costs nothing beside the algorithm.
#[inline(never)]
pub fn aba(chain: &Chain, q: &[f64], dq: &[f64], tau: &[f64]) -> Joints {
    let n = chain.n();
    let joints = chain.joints();
    let x = chain.placements(q);
    let mut velocity_product = [Vector6::zeros(); MAX_JOINTS];
    let mut inertia = [Matrix6::zeros(); MAX_JOINTS];
    let mut bias = [Vector6::zeros(); MAX_JOINTS];
    let mut v = Vector6::zeros();
    for (i, joint) in joints.iter().enumerate() {
        let joint_velocity = joint.subspace() * dq[i];
        v = x[i].motion_to_child(&v) + joint_velocity;
        velocity_product[i] = cross_motion(&v, &joint_velocity);
        inertia[i] = joint.inertia;
        bias[i] = cross_force(&v, &(joint.inertia * v));
    }
    let mut u_column = [Vector6::zeros(); MAX_JOINTS];
    let (mut d, mut u) = ([1.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
    for i in (0..n).rev() {
        // S = (axis, 0): I S is the first three columns of I times the axis.
        let axis = &joints[i].axis;
        u_column[i] = inertia[i].fixed_columns::<3>(0) * axis;
        d[i] = axis.dot(&top(&u_column[i]));
        u[i] = tau[i] - axis.dot(&top(&bias[i]));
        if i > 0 {
            let articulated = inertia[i] - u_column[i] * u_column[i].transpose() / d[i];
            let passed_bias = bias[i] + articulated * velocity_product[i] + u_column[i] * (u[i] / d[i]);
            inertia[i - 1] += x[i].inertia_to_parent(&articulated);
            bias[i - 1] += x[i].force_to_parent(&passed_bias);
        }
    }
    let mut ddq = [0.0; MAX_JOINTS];
    let mut a = base_acceleration(chain);
    for (i, joint) in joints.iter().enumerate() {
        let a_before = x[i].motion_to_child(&a) + velocity_product[i];
        ddq[i] = (u[i] - u_column[i].dot(&a_before)) / d[i];
        a = a_before + joint.subspace() * ddq[i];
    }
    ddq
}
