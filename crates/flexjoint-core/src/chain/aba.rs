//! Forward dynamics by the articulated-body algorithm (Featherstone 2008, Table 7.1;
//! T-eq. 67): q'' = M(q)^-1 (tau - C(q, q') q' - g(q)) in O(n), without forming M. It runs in
//! the folded frames (T-eq. 77, [`super::fold`]), where every joint turns about its local z:
//! S = e_z, U = I^A S is a column of I^A, d = its z entry, and I^a = I^A - U U^T / d passes to
//! the parent without its zero row and column ([`super::articulated`]).

use super::articulated::Reduced;
use super::blocks::{dot, Articulated, Spatial};
use super::fold::Frame;
use super::{Chain, Joints, MAX_JOINTS};
use crate::lane::{sin_cos, Lane, Wide};

/// q'' for joint torques `tau` at `(q, dq)` (T-eq. 67): outward, velocities and velocity-product
/// accelerations; inward, each link's articulated inertia and bias force (the link with
/// everything beyond it, as it feels through its joint); outward again, the accelerations.
/// Never inlined: the loop evaluates it at four RK4 stages, and four inlined copies made one
/// function that took the compiler many minutes, for a call that costs nothing beside the
/// algorithm.
#[inline(never)]
pub fn aba(chain: &Chain, q: &[f64], dq: &[f64], tau: &[f64]) -> Joints {
    let n = chain.n();
    let x = frames(chain, q);
    let (c, mut inertia, mut bias) = outward(chain, &x, dq);
    let (mut u_column, mut d, mut u) = ([Spatial::ZERO; MAX_JOINTS], [1.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
    for i in (0..n).rev() {
        // U = I^A e_z, d = S^T U, u = tau - S^T p^A (T-eq. 67).
        u_column[i] = inertia[i].column_z();
        d[i] = u_column[i].angular[2];
        u[i] = tau[i] - bias[i].angular[2];
        if i > 0 {
            let inverse = 1.0 / d[i];
            let scaled = scale(u_column[i], inverse);
            let articulated = Reduced::of(&inertia[i], u_column[i], scaled);
            // p^A + I^a c + U u / d, passed to the parent (T-eq. 67).
            let passed = bias[i].add(articulated.times_xy(c[i])).add(scale(scaled, u[i]));
            let parent = x[i].force_to_parent(passed);
            bias[i - 1] = bias[i - 1].add(parent);
            inertia[i - 1].add_assign(&articulated.to_parent(&x[i]));
        }
    }
    let mut ddq = [0.0; MAX_JOINTS];
    let mut a = Spatial { angular: [0.0; 3], linear: [-chain.gravity.x, -chain.gravity.y, -chain.gravity.z] };
    for i in 0..n {
        // q''_i = (u_i - U_i^T (X_i a_i-1 + c_i)) / d_i, a_i = X_i a_i-1 + c_i + S q''_i (T-eq. 67);
        // the base accelerates at -g, which puts every link under gravity (as in RNEA).
        a = x[i].motion_to_child(a).add(c[i]);
        ddq[i] = (u[i] - dot(u_column[i].angular, a.angular) - dot(u_column[i].linear, a.linear)) / d[i];
        a.angular[2] += ddq[i];
    }
    ddq
}

/// k s.
#[inline(always)]
fn scale(s: Spatial, k: f64) -> Spatial {
    let (w, v) = (s.angular, s.linear);
    Spatial { angular: [w[0] * k, w[1] * k, w[2] * k], linear: [v[0] * k, v[1] * k, v[2] * k] }
}

/// Each joint's folded frame at `q` (T-eq. 77), the sines and cosines of all joints at once as
/// the lanes of one [`Wide`] (the crate's sine, the same bits as one at a time).
#[inline(always)]
fn frames(chain: &Chain, q: &[f64]) -> [Frame; MAX_JOINTS] {
    let n = chain.n();
    let mut angles = Wide([0.0; MAX_JOINTS]);
    angles.0[..n].copy_from_slice(&q[..n]);
    let (sin, cos) = sin_cos(angles);
    let folded = chain.folded();
    let mut frames = [Frame { rotation: folded[0].origin, translation: folded[0].translation }; MAX_JOINTS];
    for i in 0..n {
        frames[i] = folded[i].frame(sin.lane(i), cos.lane(i));
    }
    frames
}

/// The outward pass (T-eq. 67): v_i = X_i v_i-1 + e_z q'_i, c_i = v_i x e_z q'_i, and each link's
/// inertia I_i and bias force v_i x* I_i v_i, the start of its articulated inertia and bias.
#[inline(always)]
fn outward(chain: &Chain, x: &[Frame; MAX_JOINTS], dq: &[f64]) -> ([Spatial; MAX_JOINTS], [Articulated; MAX_JOINTS], [Spatial; MAX_JOINTS]) {
    let folded = chain.folded();
    let mut c = [Spatial::ZERO; MAX_JOINTS];
    let mut inertia = [folded[0].blocks; MAX_JOINTS];
    let mut bias = [Spatial::ZERO; MAX_JOINTS];
    let mut v = Spatial::ZERO;
    for i in 0..chain.n() {
        v = x[i].motion_to_child(v);
        v.angular[2] += dq[i];
        c[i] = v.cross_z(dq[i]);
        inertia[i] = folded[i].blocks;
        bias[i] = v.cross_force(folded[i].body.times(v));
    }
    (c, inertia, bias)
}
