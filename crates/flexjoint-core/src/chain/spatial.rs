//! Spatial (6D) vectors of rigid-body dynamics, angular part first (Featherstone, "Rigid Body
//! Dynamics Algorithms", 2008, ch. 2; the order Pinocchio uses): a motion is (omega, v), a force
//! (n, f), both in the frame of the body they belong to, taken at its origin (T-eqs. 58-61).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// [a]x: the matrix of a x b = [a]x b.
#[inline(always)]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The angular part of a spatial vector.
#[inline(always)]
pub fn top(x: &Vector6<f64>) -> Vector3<f64> {
    x.fixed_rows::<3>(0).into_owned()
}

/// The linear part of a spatial vector.
#[inline(always)]
pub fn bottom(x: &Vector6<f64>) -> Vector3<f64> {
    x.fixed_rows::<3>(3).into_owned()
}

/// (a, b) as one spatial vector.
#[inline(always)]
pub fn join(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// The motion cross product v x m (T-eq. 59): (w x m_w, w x m_v + v x m_w).
#[inline(always)]
pub fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let (w, lin, mw, mv) = (top(v), bottom(v), top(m), bottom(m));
    join(&w.cross(&mw), &(w.cross(&mv) + lin.cross(&mw)))
}

/// The force cross product v x* f (T-eq. 59): (w x f_n + v x f_f, w x f_f).
#[inline(always)]
pub fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, lin, n, force) = (top(v), bottom(v), top(f), bottom(f));
    join(&(w.cross(&n) + lin.cross(&force)), &w.cross(&force))
}

/// Where a child frame sits in its parent: x_parent = rotation x_child + translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Placement {
    /// A motion of the parent's frame in the child's frame (T-eq. 60):
    /// (R^T w, R^T (v + w x p)).
    #[inline(always)]
    pub fn motion_to_child(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let rt = self.rotation.transpose();
        let (w, v) = (top(m), bottom(m));
        join(&(rt * w), &(rt * (v + w.cross(&self.translation))))
    }

    /// A force of the child's frame in the parent's frame, the dual of
    /// [`Placement::motion_to_child`] (T-eq. 60): (R n + p x R f, R f).
    #[inline(always)]
    pub fn force_to_parent(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let rf = self.rotation * bottom(f);
        join(&(self.rotation * top(f) + self.translation.cross(&rf)), &rf)
    }

    /// [`Placement::motion_to_child`] as a 6x6 matrix X: X^T is [`Placement::force_to_parent`].
    pub fn motion_matrix(&self) -> Matrix6<f64> {
        let rt = self.rotation.transpose();
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-rt * skew(&self.translation)));
        x
    }

    /// X^T A X with X = [`Placement::motion_matrix`], for a symmetric `a` of the child's frame
    /// (an articulated inertia): the inertia in the parent's frame, by 3x3 blocks (Featherstone
    /// 2008, eq. 2.66) rather than two 6x6 products. With A' = diag(R, R) A diag(R, R)^T and
    /// P = [p]x: [[A11' + P A21' - (A12' + P A22') P, A12' + P A22'], [(A12' + P A22')^T, A22']].
    #[inline(always)]
    pub fn inertia_to_parent(&self, a: &Matrix6<f64>) -> Matrix6<f64> {
        let (r, rt) = (&self.rotation, self.rotation.transpose());
        let rotated = |row: usize, column: usize| -> Matrix3<f64> { r * a.fixed_view::<3, 3>(row, column) * rt };
        let (a11, a12, a22) = (rotated(0, 0), rotated(0, 3), rotated(3, 3));
        let p = skew(&self.translation);
        let top_right = a12 + p * a22;
        let top_left = a11 + p * a12.transpose() - top_right * p;
        let mut out = Matrix6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&top_left);
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&top_right);
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&top_right.transpose());
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&a22);
        out
    }
}

/// The spatial inertia at a body's origin of mass `mass` with centre of mass `com` and
/// rotational inertia `about_com` (T-eq. 61):
/// [[I_c + m [c]x [c]x^T, m [c]x], [m [c]x^T, m 1]].
pub fn body_inertia(mass: f64, com: &Vector3<f64>, about_com: &Matrix3<f64>) -> Matrix6<f64> {
    let c = skew(com);
    let mut inertia = Matrix6::zeros();
    inertia.fixed_view_mut::<3, 3>(0, 0).copy_from(&(about_com + mass * c * c.transpose()));
    inertia.fixed_view_mut::<3, 3>(0, 3).copy_from(&(mass * c));
    inertia.fixed_view_mut::<3, 3>(3, 0).copy_from(&(mass * c.transpose()));
    inertia.fixed_view_mut::<3, 3>(3, 3).copy_from(&(mass * Matrix3::identity()));
    inertia
}

#[cfg(test)]
mod tests {
    use super::*;

    fn placement() -> Placement {
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        Placement { rotation, translation: Vector3::new(0.2, -0.5, 0.9) }
    }

    #[test]
    fn the_force_transform_is_the_transpose_of_the_motion_transform() {
        let p = placement();
        let (m, f) = (Vector6::new(0.1, -2.0, 0.5, 3.0, 0.7, -1.2), Vector6::new(-0.4, 1.5, 2.2, 0.3, -0.9, 1.1));
        let x = p.motion_matrix();
        assert!((x * m - p.motion_to_child(&m)).norm() < 1e-14);
        assert!((x.transpose() * f - p.force_to_parent(&f)).norm() < 1e-14);
        // Power is frame-independent: f_parent . m_parent = f_child . m_child.
        assert!((p.force_to_parent(&f).dot(&m) - f.dot(&p.motion_to_child(&m))).abs() < 1e-13);
    }

    #[test]
    fn the_inertia_transform_by_blocks_is_x_transpose_a_x() {
        let p = placement();
        let about_com = Matrix3::new(0.2, 0.01, 0.0, 0.01, 0.3, -0.02, 0.0, -0.02, 0.25);
        let a = body_inertia(2.5, &Vector3::new(0.3, -0.1, 0.4), &about_com);
        let x = p.motion_matrix();
        let by_blocks = p.inertia_to_parent(&a);
        assert!((by_blocks - x.transpose() * a * x).norm() < 1e-13 * a.norm());
        // Symmetric as an inertia is (to rounding: its blocks are products taken in one order).
        assert!((by_blocks - by_blocks.transpose()).norm() < 1e-14 * a.norm());
    }

    #[test]
    fn the_cross_products_are_dual() {
        // (v x m) . f = -m . (v x* f) (Featherstone eq. 2.31).
        let v = Vector6::new(0.3, -1.0, 0.2, 0.5, 1.4, -0.6);
        let m = Vector6::new(-0.7, 0.1, 0.9, 2.0, -0.3, 0.4);
        let f = Vector6::new(1.1, 0.6, -0.8, -0.2, 0.5, 1.9);
        assert!((cross_motion(&v, &m).dot(&f) + m.dot(&cross_force(&v, &f))).abs() < 1e-14);
    }

    #[test]
    fn the_body_inertia_gives_the_momentum_about_the_origin() {
        let (mass, com) = (2.5, Vector3::new(0.3, -0.1, 0.4));
        let about_com = Matrix3::new(0.2, 0.01, 0.0, 0.01, 0.3, -0.02, 0.0, -0.02, 0.25);
        let v = Vector6::new(0.4, -0.2, 1.0, 0.7, 0.1, -0.5);
        let h = body_inertia(mass, &com, &about_com) * v;
        let (w, lin) = (top(&v), bottom(&v));
        let p = mass * (lin + w.cross(&com));
        assert!((bottom(&h) - p).norm() < 1e-14);
        assert!((top(&h) - (about_com * w + com.cross(&p))).norm() < 1e-14);
    }
}
