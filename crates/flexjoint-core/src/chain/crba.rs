//! The joint-space inertia matrix by the composite-rigid-body algorithm (Featherstone 2008,
//! Table 6.2; T-eq. 66).

use nalgebra::Matrix6;

use super::{Chain, MAX_JOINTS};

/// M(q), symmetric positive definite; entries past `chain.n()` are zero. Inward, each joint's
/// composite inertia (its link and all beyond) gives its column: the force it takes to turn
/// that joint at unit acceleration, read on each joint's axis back to the base.
pub fn crba(chain: &Chain, q: &[f64]) -> [[f64; MAX_JOINTS]; MAX_JOINTS] {
    let x = chain.placements(q);
    let joints = chain.joints();
    let mut composite = [Matrix6::zeros(); MAX_JOINTS];
    for (c, joint) in composite.iter_mut().zip(joints) {
        *c = joint.inertia;
    }
    let mut m = [[0.0; MAX_JOINTS]; MAX_JOINTS];
    for i in (0..chain.n()).rev() {
        let mut force = composite[i] * joints[i].subspace();
        m[i][i] = joints[i].subspace().dot(&force);
        for j in (0..i).rev() {
            force = x[j + 1].force_to_parent(&force);
            m[i][j] = joints[j].subspace().dot(&force);
            m[j][i] = m[i][j];
        }
        if i > 0 {
            let to_child = x[i].motion_matrix();
            let passed = to_child.transpose() * composite[i] * to_child;
            composite[i - 1] += passed;
        }
    }
    m
}
