//! What a joint passes inward in the articulated-body algorithm (T-eq. 67), in its folded frame
//! (T-eq. 77): I^a = I^A - U U^T / d with U = I^A e_z and d = U_z. I^a e_z = U - U = 0, so the
//! angular z row and column of I^a are zero (taken as exactly zero: they are rounding), and
//! I^a is 15 numbers: the xy block of aa, the x and y rows of al, and ll. The transform to the
//! parent, X^T I^a X (T-eq. 60; Featherstone 2008, eq. 2.66, by 3x3 blocks as in
//! [`super::spatial::Placement::inertia_to_parent`]), skips the products with those zeros.

use super::blocks::{cross, dot, matrix, Articulated, Spatial, M3, V3};
use super::fold::{turn_z, Along, Frame, Permutation, SignedFrame};

/// I^a of one joint, the blocks without their zero z row and column (T-eq. 67).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reduced {
    /// aa's x, y rows and columns (symmetric).
    pub aa: [[f64; 2]; 2],
    /// al's x and y rows.
    pub al: [V3; 2],
    /// ll (symmetric).
    pub ll: M3,
}

/// The upper triangle of `m` mirrored: a symmetric block of products taken in one order.
#[inline(always)]
fn mirrored(m: M3) -> M3 {
    [[m[0][0], m[0][1], m[0][2]], [m[0][1], m[1][1], m[1][2]], [m[0][2], m[1][2], m[2][2]]]
}

impl Reduced {
    /// I^A - U U^T / d (T-eq. 67), with `scaled` = U / d.
    #[inline(always)]
    pub fn of(inertia: &Articulated, u: Spatial, scaled: Spatial) -> Reduced {
        let (ua, ul, ka, kl) = (u.angular, u.linear, scaled.angular, scaled.linear);
        let aa = inertia.aa;
        let al = |r: usize| {
            let row = inertia.al[r];
            [row[0] - ua[r] * kl[0], row[1] - ua[r] * kl[1], row[2] - ua[r] * kl[2]]
        };
        Reduced {
            aa: [[aa[0][0] - ua[0] * ka[0], aa[0][1] - ua[0] * ka[1]], [aa[0][1] - ua[0] * ka[1], aa[1][1] - ua[1] * ka[1]]],
            al: [al(0), al(1)],
            ll: mirrored(matrix(|r, c| inertia.ll[r][c] - ul[r] * kl[c])),
        }
    }

    /// I^a m for a motion with no angular or linear z part (the joint's c_i, T-eq. 67).
    #[inline(always)]
    pub fn times_xy(&self, m: Spatial) -> Spatial {
        let (w, v) = (m.angular, m.linear);
        let angular = |r: usize| self.aa[r][0] * w[0] + self.aa[r][1] * w[1] + self.al[r][0] * v[0] + self.al[r][1] * v[1];
        let linear = |c: usize| self.al[0][c] * w[0] + self.al[1][c] * w[1] + self.ll[c][0] * v[0] + self.ll[c][1] * v[1];
        Spatial { angular: [angular(0), angular(1), 0.0], linear: [linear(0), linear(1), linear(2)] }
    }

    /// X^T I^a X for the joint's frame (R, p) (T-eq. 60 and Featherstone 2008, eq. 2.66): with
    /// the blocks rotated, A' = R A R^T, B' = R B R^T, C' = R C R^T, and P = [p]x,
    /// [[A' + P B'^T - T P, T], [T^T, C']] with T = B' + P C'. R A and R B use only R's x and y
    /// columns (A's and B's z rows are zero).
    #[inline(always)]
    pub fn to_parent(&self, frame: &Frame) -> Articulated {
        let (r, p) = (&frame.rotation, frame.translation);
        // R A (3x2, its z column unused), then A' = (R A) R^T over the x, y columns of R.
        let ra = matrix(|i, k| if k < 2 { r[i][0] * self.aa[0][k] + r[i][1] * self.aa[1][k] } else { 0.0 });
        let a = mirrored(matrix(|i, j| ra[i][0] * r[j][0] + ra[i][1] * r[j][1]));
        // R B (3x3 from B's x, y rows), then B' = (R B) R^T.
        let rb = matrix(|i, c| r[i][0] * self.al[0][c] + r[i][1] * self.al[1][c]);
        let b = matrix(|i, j| dot(rb[i], r[j]));
        // R C (C symmetric: its column j is its row j), then C' = (R C) R^T.
        let rc = matrix(|i, j| dot(r[i], self.ll[j]));
        let c = mirrored(matrix(|i, j| dot(rc[i], r[j])));
        translated(a, b, c, &p)
    }

    /// [`Reduced::to_parent`] for a placement R = O Rz(q) with O a signed permutation (T-eq. 77):
    /// the blocks turned by Rz(q), where the zero z row and column stay zero (a 2-D rotation of
    /// the xy parts), then their entries picked and negated by O, then the translation.
    #[inline(always)]
    pub fn to_parent_signed(&self, frame: &SignedFrame, o: &impl Permutation) -> Articulated {
        let (s, c) = (frame.sin, frame.cos);
        // Rz A Rz^T of the xy block: G A G^T with G = [[c, -s], [s, c]].
        let aa = self.aa;
        let ga = [[c * aa[0][0] - s * aa[0][1], c * aa[0][1] - s * aa[1][1]], [s * aa[0][0] + c * aa[0][1], s * aa[0][1] + c * aa[1][1]]];
        let (xx, xy, yy) = (ga[0][0] * c - ga[0][1] * s, ga[0][0] * s + ga[0][1] * c, ga[1][0] * s + ga[1][1] * c);
        let a = [[xx, xy, 0.0], [xy, yy, 0.0], [0.0, 0.0, 0.0]];
        // Rz B Rz^T: B's x and y rows combined (its z row is zero), then each row turned.
        let [b0, b1] = turn_rows(s, c, self.al[0], self.al[1]);
        let b = [turn_z(s, c, b0), turn_z(s, c, b1), [0.0; 3]];
        // Rz C Rz^T: the rows combined, then each turned.
        let [l0, l1] = turn_rows(s, c, self.ll[0], self.ll[1]);
        let l = mirrored([turn_z(s, c, l0), turn_z(s, c, l1), turn_z(s, c, self.ll[2])]);
        let (a, b, l, p) = (o.sandwich(&a), o.sandwich(&b), o.sandwich(&l), frame.translation);
        match frame.along {
            // X^T I X by a rotation alone (Featherstone 2008, eq. 2.66 with P = 0).
            Along::Origin => Articulated { aa: a, al: b, ll: l },
            Along::Axis(0) => translated(a, b, l, &OnAxis::<0>(p[0])),
            Along::Axis(1) => translated(a, b, l, &OnAxis::<1>(p[1])),
            Along::Axis(_) => translated(a, b, l, &OnAxis::<2>(p[2])),
            Along::Anywhere => translated(a, b, l, &p),
        }
    }
}

/// The x and y rows of Rz M from M's rows x and y: (c x - s y, s x + c y).
#[inline(always)]
fn turn_rows(s: f64, c: f64, x: V3, y: V3) -> [V3; 2] {
    [[c * x[0] - s * y[0], c * x[1] - s * y[1], c * x[2] - s * y[2]], [s * x[0] + c * y[0], s * x[1] + c * y[1], s * x[2] + c * y[2]]]
}

/// A translation p as the inertias are moved by it: p x v.
trait Lever {
    fn cross(&self, v: V3) -> V3;
}

impl Lever for V3 {
    #[inline(always)]
    fn cross(&self, v: V3) -> V3 {
        cross(*self, v)
    }
}

/// p = s e_AXIS: p x v = s (e_AXIS x v), two products. The zero entry is -0.0, which adds
/// nothing to any number (x + -0.0 = x, for x = +-0.0 too), so the compiler drops the
/// additions of it; the general p x v there adds a product with 0, which gives the same value
/// (the sign of a zero sum aside).
struct OnAxis<const AXIS: usize>(f64);

impl<const AXIS: usize> Lever for OnAxis<AXIS> {
    #[inline(always)]
    fn cross(&self, v: V3) -> V3 {
        let s = self.0;
        match AXIS {
            0 => [-0.0, -(s * v[2]), s * v[1]],
            1 => [s * v[2], -0.0, -(s * v[0])],
            _ => [-(s * v[1]), s * v[0], -0.0],
        }
    }
}

/// The inertia with rotated blocks A', B', C' moved by the translation p (Featherstone 2008,
/// eq. 2.66): [[A' + P B'^T - T P, T], [T^T, C']] with P = [p]x and T = B' + P C'.
#[inline(always)]
fn translated(a: M3, b: M3, c: M3, p: &impl Lever) -> Articulated {
    // T = B' + P C': column j of P C' is p x (column j of C') = p x (row j of C').
    let pc = [p.cross(c[0]), p.cross(c[1]), p.cross(c[2])];
    let t = matrix(|i, j| b[i][j] + pc[j][i]);
    // (P B'^T)_ij = (p x B'_j)_i and (-T P)_ij = (p x T_i)_j, T_i the rows.
    let pb = [p.cross(b[0]), p.cross(b[1]), p.cross(b[2])];
    let pt = [p.cross(t[0]), p.cross(t[1]), p.cross(t[2])];
    let aa = mirrored(matrix(|i, j| a[i][j] + pb[j][i] + pt[i][j]));
    Articulated { aa, al: t, ll: c }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::fold::{JointFrame, Signed};
    use crate::chain::spatial::{body_inertia, Placement};
    use nalgebra::{Matrix3, Matrix6, Vector3};

    /// A translation along one axis, or none, moves an inertia as the general one does: the
    /// same values (`==`, which takes -0.0 for 0.0), with the products by p's zeros left out.
    #[test]
    fn a_translation_along_an_axis_is_the_general_one() {
        let x = |k: usize| (k as f64 * 0.7 + 0.3).sin();
        let block = |k: usize| matrix(|r, c| x(k + 3 * r.max(c) + r.min(c)));
        let (a, b, c) = (block(0), matrix(|r, col| x(20 + 3 * r + col)), block(40));
        let general = |p: V3| translated(a, b, c, &p);
        let blocks = |m: Articulated| [m.aa, m.al, m.ll];
        assert_eq!(blocks(general([0.0; 3])), [a, b, c]);
        for s in [0.0825, -0.316, 1e-300] {
            assert_eq!(blocks(translated(a, b, c, &OnAxis::<0>(s))), blocks(general([s, 0.0, 0.0])));
            assert_eq!(blocks(translated(a, b, c, &OnAxis::<1>(s))), blocks(general([0.0, s, 0.0])));
            assert_eq!(blocks(translated(a, b, c, &OnAxis::<2>(s))), blocks(general([0.0, 0.0, s])));
        }
        assert_eq!(Along::of([0.0, -0.0, 0.0]), Along::Origin);
        assert_eq!(Along::of([0.0, -0.316, 0.0]), Along::Axis(1));
        assert_eq!(Along::of([-0.0825, 0.384, 0.0]), Along::Anywhere);
    }

    #[test]
    fn the_reduced_transform_is_the_general_one() {
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let translation = Vector3::new(0.2, -0.5, 0.9);
        let about_com = Matrix3::new(0.2, 0.01, 0.0, 0.01, 0.3, -0.02, 0.0, -0.02, 0.25);
        let full = body_inertia(2.5, &Vector3::new(0.3, -0.1, 0.4), &about_com);
        // I - U U^T / d with U = I e_z (angular z): the z row and column vanish.
        let u = full.column(2).into_owned();
        let a: Matrix6<f64> = full - u * u.transpose() / u[2];
        let blocks = Articulated {
            aa: core::array::from_fn(|r| core::array::from_fn(|c| full[(r, c)])),
            al: core::array::from_fn(|r| core::array::from_fn(|c| full[(r, c + 3)])),
            ll: core::array::from_fn(|r| core::array::from_fn(|c| full[(r + 3, c + 3)])),
        };
        let column = blocks.column_z();
        let d = column.angular[2];
        let scaled = Spatial { angular: column.angular.map(|x| x / d), linear: column.linear.map(|x| x / d) };
        let reduced = Reduced::of(&blocks, column, scaled);
        let frame = Frame {
            rotation: core::array::from_fn(|r| core::array::from_fn(|c| rotation[(r, c)])),
            translation: [translation.x, translation.y, translation.z],
        };
        let ours = reduced.to_parent(&frame);
        let theirs = Placement { rotation, translation }.inertia_to_parent(&a);
        for r in 0..3 {
            for c in 0..3 {
                for (x, y) in [(ours.aa[r][c], theirs[(r, c)]), (ours.al[r][c], theirs[(r, c + 3)]), (ours.ll[r][c], theirs[(r + 3, c + 3)])] {
                    assert!((x - y).abs() < 1e-13 * full.norm(), "{r} {c}: {x} {y}");
                }
            }
        }
        // R = O Rz(q) with O a signed permutation (a cyclic shift of the axes with a sign
        // flipped, as for a turn of 90 degrees about x): the signed path gives the general
        // path's blocks, and its motions and forces.
        let o: M3 = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];
        let (sin, cos) = (0.7f64.sin(), 0.7f64.cos());
        let rz: M3 = [[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]];
        let p = [translation.x, translation.y, translation.z];
        let origin = Signed::of(&o).expect("a signed permutation");
        let signed = SignedFrame { sin, cos, origin: &origin, translation: p, along: Along::of(p) };
        let general = Frame { rotation: matrix(|r, c| (0..3).map(|k| o[r][k] * rz[k][c]).sum()), translation: p };
        let (ours, theirs) = (reduced.to_parent_signed(&signed, &origin), reduced.to_parent(&general));
        for (x, y) in [(ours.aa, theirs.aa), (ours.al, theirs.al), (ours.ll, theirs.ll)] {
            for (a, b) in x.iter().flatten().zip(y.iter().flatten()) {
                assert!((a - b).abs() < 1e-14 * full.norm(), "{x:?} {y:?}");
            }
        }
        let m = Spatial { angular: [0.3, -0.8, 0.5], linear: [1.1, 0.4, -0.6] };
        for (x, y) in [(signed.motion_to_child(m), general.motion_to_child(m)), (signed.force_to_parent(m), general.force_to_parent(m))] {
            for (a, b) in x.angular.iter().chain(&x.linear).zip(y.angular.iter().chain(&y.linear)) {
                assert!((a - b).abs() < 1e-15, "{x:?} {y:?}");
            }
        }
        // I^a m for a motion without z parts.
        let m = Spatial { angular: [0.3, -0.8, 0.0], linear: [1.1, 0.4, 0.0] };
        let product = a * nalgebra::Vector6::new(0.3, -0.8, 0.0, 1.1, 0.4, 0.0);
        let ours = reduced.times_xy(m);
        for k in 0..3 {
            assert!((ours.angular[k] - product[k]).abs() < 1e-13 && (ours.linear[k] - product[k + 3]).abs() < 1e-13);
        }
    }
}
