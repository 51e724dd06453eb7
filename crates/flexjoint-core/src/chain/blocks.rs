//! The articulated-body algorithm's quantities as plain arrays of 3-vectors and 3x3 blocks, in
//! the folded frames of [`super::fold`] (each joint turning about its local z): a spatial
//! vector is two 3-vectors (angular first, T-eqs. 58-59), an articulated inertia its three
//! blocks. Plain arrays because every size is fixed and every loop short: the compiler unrolls
//! them without nalgebra's generic layers, and a product that a block's zeros make trivial is
//! not written at all.

/// A 3-vector.
pub type V3 = [f64; 3];
/// A 3x3 matrix, rows first.
pub type M3 = [[f64; 3]; 3];

#[inline(always)]
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline(always)]
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// m x.
#[inline(always)]
pub fn mul(m: &M3, x: V3) -> V3 {
    [dot(m[0], x), dot(m[1], x), dot(m[2], x)]
}

/// m^T x.
#[inline(always)]
pub fn mul_t(m: &M3, x: V3) -> V3 {
    let column = |j: usize| m[0][j] * x[0] + m[1][j] * x[1] + m[2][j] * x[2];
    [column(0), column(1), column(2)]
}

/// The 3x3 matrix of f(row, column): explicit loops, which the compiler unrolls and inlines
/// (`core::array::from_fn`'s and `map`'s closures were left as calls in the chain's hot loop).
#[inline(always)]
pub fn matrix(f: impl Fn(usize, usize) -> f64) -> M3 {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = f(r, c);
        }
    }
    m
}

/// A spatial motion (w, v) or force (n, f), angular part first (T-eq. 58).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spatial {
    pub angular: V3,
    pub linear: V3,
}

impl Spatial {
    pub const ZERO: Spatial = Spatial { angular: [0.0; 3], linear: [0.0; 3] };

    #[inline(always)]
    pub fn add(self, other: Spatial) -> Spatial {
        Spatial { angular: add(self.angular, other.angular), linear: add(self.linear, other.linear) }
    }

    /// The force cross product self x* f (T-eq. 59): (w x n + v x f, w x f).
    #[inline(always)]
    pub fn cross_force(self, f: Spatial) -> Spatial {
        let angular = add(cross(self.angular, f.angular), cross(self.linear, f.linear));
        Spatial { angular, linear: cross(self.angular, f.linear) }
    }

    /// The motion cross product self x (e_z qd) (T-eq. 59 with m = (e_z qd, 0)):
    /// (w x e_z qd, v x e_z qd) = qd (w_y, -w_x, 0, v_y, -v_x, 0).
    #[inline(always)]
    pub fn cross_z(self, qd: f64) -> Spatial {
        let (w, v) = (self.angular, self.linear);
        Spatial { angular: [w[1] * qd, -w[0] * qd, 0.0], linear: [v[1] * qd, -v[0] * qd, 0.0] }
    }
}

/// A link's rigid-body inertia at its joint's origin by its parameters (T-eq. 61): mass m, first
/// moment m c, and rotational inertia about the origin I_o = I_c + m [c]x [c]x^T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    pub mass: f64,
    pub moment: V3,
    pub about_origin: M3,
}

impl Body {
    /// I v = (I_o w + m c x v, m v - m c x w) (T-eq. 61 times v), without the 6x6.
    #[inline(always)]
    pub fn times(&self, v: Spatial) -> Spatial {
        let angular = add(mul(&self.about_origin, v.angular), cross(self.moment, v.linear));
        let linear = add([self.mass * v.linear[0], self.mass * v.linear[1], self.mass * v.linear[2]], cross(v.angular, self.moment));
        Spatial { angular, linear }
    }

    /// This inertia plus `other`, as the inward pass adds a link's own to what its child passes
    /// (T-eq. 67): [`Body::blocks`] + `other` without the additions of the blocks' zeros, the
    /// diagonal of m [c]x and the off-diagonal of m 1 (the same values).
    #[inline(always)]
    pub fn plus(&self, other: &Articulated) -> Articulated {
        let ([x, y, z], m) = (self.moment, self.mass);
        let (a, l) = (other.al, other.ll);
        Articulated {
            aa: matrix(|r, c| self.about_origin[r][c] + other.aa[r][c]),
            al: [[a[0][0], a[0][1] - z, a[0][2] + y], [a[1][0] + z, a[1][1], a[1][2] - x], [a[2][0] - y, a[2][1] + x, a[2][2]]],
            ll: [[l[0][0] + m, l[0][1], l[0][2]], [l[1][0], l[1][1] + m, l[1][2]], [l[2][0], l[2][1], l[2][2] + m]],
        }
    }

    /// The same inertia as the blocks of a 6x6 (T-eq. 61): [[I_o, m [c]x], [m [c]x^T, m 1]].
    pub fn blocks(&self) -> Articulated {
        let [x, y, z] = self.moment;
        let m = self.mass;
        Articulated { aa: self.about_origin, al: [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]], ll: [[m, 0.0, 0.0], [0.0, m, 0.0], [0.0, 0.0, m]] }
    }
}

/// A symmetric 6x6 inertia by its blocks [[aa, al], [al^T, ll]] (aa, ll symmetric).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Articulated {
    pub aa: M3,
    pub al: M3,
    pub ll: M3,
}

impl Articulated {
    /// Column z of the angular rows and columns, I e_z (the joint's U = I^A S, T-eq. 67):
    /// (aa[.][2], al[2][.]).
    #[inline(always)]
    pub fn column_z(&self) -> Spatial {
        Spatial { angular: [self.aa[0][2], self.aa[1][2], self.aa[2][2]], linear: self.al[2] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A link's inertia plus another is the sum of their blocks, entry by entry: the same
    /// values without the additions of the blocks' zeros.
    #[test]
    fn a_body_plus_an_inertia_is_the_sum_of_their_blocks() {
        let x = |k: usize| (k as f64 * 0.61 + 0.2).sin();
        let body = Body { mass: 2.5, moment: [x(0), x(1), x(2)], about_origin: matrix(|r, c| x(3 + 3 * r.max(c) + r.min(c))) };
        let other = Articulated { aa: matrix(|r, c| x(20 + 3 * r + c)), al: matrix(|r, c| x(30 + 3 * r + c)), ll: matrix(|r, c| x(40 + 3 * r + c)) };
        let (blocks, sum) = (body.blocks(), |a: &M3, b: &M3| matrix(|r, c| a[r][c] + b[r][c]));
        let expected = Articulated { aa: sum(&blocks.aa, &other.aa), al: sum(&blocks.al, &other.al), ll: sum(&blocks.ll, &other.ll) };
        assert_eq!(body.plus(&other), expected);
    }
}
