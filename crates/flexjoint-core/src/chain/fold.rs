//! Each joint's axis folded into its frame's z (T-eq. 77): the frames in which the
//! articulated-body algorithm runs. Joint i's folded frame is its URDF frame turned by a fixed
//! rotation A_i with A_i e_z = a_i, so that the joint turns about its local z:
//!
//! ```text
//! R_i(q) = O_i Rz(q_i),  O_i = A_i-1^T R_origin,i A_i,  p_i = A_i-1^T p_origin,i,
//! c_i = A_i^T c,  I_o,i = A_i^T I_o A_i   (A_0 = 1: the base frame is the base's)
//! ```
//!
//! The rotation is then a few products of cos q and sin q, S = e_z, and U = I^A S a column of
//! I^A. The results are joint-space (q''), so the frames do not show outside.

use nalgebra::Vector3;

use super::blocks::{add, cross, dot, mul, mul_t, Articulated, Body, Spatial, M3, V3};
use super::Joint;

/// A joint in its folded frame (T-eq. 77): its fixed part O_i, p_i and its link's inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Folded {
    pub origin: M3,
    pub translation: V3,
    pub body: Body,
    /// `body` as the blocks the inward pass starts from.
    pub blocks: Articulated,
}

/// A rotation A with A e_z = `axis` (a unit vector): columns (x, y, axis), x the first of e_x,
/// e_y not near the axis made orthogonal to it, y = axis x x. The identity for axis = e_z,
/// exactly, so a chain with z axes (the Panda) keeps its URDF frames.
pub fn axis_frame(axis: &Vector3<f64>) -> M3 {
    let a = [axis.x, axis.y, axis.z];
    let h = if axis.x.abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let along = dot(h, a);
    let x = [h[0] - along * a[0], h[1] - along * a[1], h[2] - along * a[2]];
    let length = crate::math::sqrt(dot(x, x));
    let x = [x[0] / length, x[1] / length, x[2] / length];
    let y = cross(a, x);
    core::array::from_fn(|r| [x[r], y[r], a[r]])
}

/// a^T m b.
fn sandwich(a: &M3, m: &M3, b: &M3) -> M3 {
    let mb: M3 = core::array::from_fn(|r| mul_t(b, m[r]));
    core::array::from_fn(|r| core::array::from_fn(|c| (0..3).map(|k| a[k][r] * mb[k][c]).sum()))
}

impl Folded {
    /// `joint` folded with its own axis frame and the previous joint's (T-eq. 77).
    pub fn new(joint: &Joint, frame: &M3, previous: &M3) -> Folded {
        let o = &joint.origin;
        let origin_rotation: M3 = core::array::from_fn(|r| core::array::from_fn(|c| o.rotation[(r, c)]));
        let about_origin: M3 = core::array::from_fn(|r| core::array::from_fn(|c| joint.inertia[(r, c)]));
        let moment = joint.com * joint.mass;
        let body = Body {
            mass: joint.mass,
            moment: mul_t(frame, [moment.x, moment.y, moment.z]),
            about_origin: sandwich(frame, &about_origin, frame),
        };
        Folded {
            origin: sandwich(previous, &origin_rotation, frame),
            translation: mul_t(previous, [o.translation.x, o.translation.y, o.translation.z]),
            body,
            blocks: body.blocks(),
        }
    }

    /// The joint's placement at (sin q, cos q): R = O Rz(q) (T-eq. 77), translation p.
    #[inline(always)]
    pub fn frame(&self, sin: f64, cos: f64) -> Frame {
        let o = &self.origin;
        let row = |r: usize| [o[r][0] * cos + o[r][1] * sin, o[r][1] * cos - o[r][0] * sin, o[r][2]];
        let rotation = [row(0), row(1), row(2)];
        Frame { rotation, translation: self.translation }
    }
}

/// A folded joint's moving frame in the previous one: x_parent = rotation x_child + translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub rotation: M3,
    pub translation: V3,
}

impl Frame {
    /// A motion of the parent's frame in the child's (T-eq. 60): (R^T w, R^T (v + w x p)).
    #[inline(always)]
    pub fn motion_to_child(&self, m: Spatial) -> Spatial {
        let r = &self.rotation;
        Spatial { angular: mul_t(r, m.angular), linear: mul_t(r, add(m.linear, cross(m.angular, self.translation))) }
    }

    /// A force of the child's frame in the parent's (T-eq. 60): (R n + p x R f, R f).
    #[inline(always)]
    pub fn force_to_parent(&self, f: Spatial) -> Spatial {
        let linear = mul(&self.rotation, f.linear);
        Spatial { angular: add(mul(&self.rotation, f.angular), cross(self.translation, linear)), linear }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_axis_frame_is_a_rotation_taking_z_to_the_axis() {
        let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(axis_frame(&Vector3::z()), identity);
        for axis in [Vector3::x(), -Vector3::z(), Vector3::new(0.95, 0.1, -0.2), Vector3::new(-0.3, 0.5, 0.7)] {
            let axis = axis.normalize();
            let a = axis_frame(&axis);
            let ata = sandwich(&a, &identity, &a);
            for (r, row) in ata.iter().enumerate() {
                for (c, x) in row.iter().enumerate() {
                    assert!((x - identity[r][c]).abs() < 1e-15, "{axis:?}: {ata:?}");
                }
            }
            assert!((mul(&a, [0.0, 0.0, 1.0])[0] - axis.x).abs() < 1e-15);
            // det = +1: x x y = axis.
            let columns: [V3; 3] = core::array::from_fn(|c| [a[0][c], a[1][c], a[2][c]]);
            assert!((dot(cross(columns[0], columns[1]), columns[2]) - 1.0).abs() < 1e-15);
        }
    }
}
