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

use super::articulated::Reduced;
use super::blocks::{add, cross, dot, matrix, mul, mul_t, Articulated, Body, Spatial, M3, V3};
use super::Joint;

/// A joint in its folded frame (T-eq. 77): its fixed part O_i, p_i and its link's inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Folded {
    pub origin: M3,
    pub translation: V3,
    /// Which of p's entries are zero.
    pub along: Along,
    pub body: Body,
    /// `body` as the blocks the inward pass starts from.
    pub blocks: Articulated,
}

/// Where a joint's translation p lies: at the origin, along one axis, or anywhere. Robot
/// descriptions mostly place each joint along one axis of its parent's frame (the Panda: four of
/// its seven, and two at the origin; Denavit-Hartenberg's a and d are each along one), and the
/// inward pass of the signed path ([`SignedFrame`]) then moves an inertia by p with fewer
/// products ([`super::articulated`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Along {
    Origin,
    /// The axis 0, 1 or 2 (x, y, z) of p's one nonzero entry.
    Axis(usize),
    Anywhere,
}

impl Along {
    /// Where `p` lies, by its entries that are exactly zero.
    pub fn of(p: V3) -> Along {
        let nonzero: usize = p.iter().filter(|x| **x != 0.0).count();
        match nonzero {
            0 => Along::Origin,
            1 => Along::Axis(p.iter().position(|x| *x != 0.0).expect("one nonzero entry")),
            _ => Along::Anywhere,
        }
    }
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
        let origin = sandwich(previous, &origin_rotation, frame);
        let translation = mul_t(previous, [o.translation.x, o.translation.y, o.translation.z]);
        Folded {
            origin,
            translation,
            along: Along::of(translation),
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

/// A rotation that is a signed permutation: row r of it is sign_r e_(index_r)^T, so
/// (O x)_r = sign_r x_(index_r). Most robot descriptions turn each joint's frame by multiples of
/// 90 degrees (the Panda's O_i are 1 and turns of +-90 degrees about x), and then the ABA moves
/// its quantities through O_i by picking and negating entries instead of 3x3 products.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signed {
    pub index: [usize; 3],
    pub sign: [f64; 3],
    /// O^T's: (O^T x)_c = back_sign_c x_(back_c).
    pub back: [usize; 3],
    pub back_sign: [f64; 3],
    /// Which of [`KNOWN`] it is, if one.
    pub known: Option<usize>,
}

/// How far an entry of O may be from 0 or +-1 and O still count as a signed permutation: the
/// rounding of rpy angles that are multiples of pi/2 (cos(pi/2) = 6.1e-17 in floating point).
const SIGNED_TOLERANCE: f64 = 1e-12;

/// The signed permutations that the ABA applies with their indices and signs known to the
/// compiler ([`Known`]): 1 and the turns of +90 and -90 degrees about x, the O_i of the Panda
/// and of most descriptions by Denavit-Hartenberg parameters (twists of 0 and +-90 degrees).
pub const KNOWN: [Signed; 3] = [
    Signed::IDENTITY,
    // The turn of +90 degrees about x: (O x) = (x0, -x2, x1).
    Signed { index: [0, 2, 1], sign: [1.0, -1.0, 1.0], back: [0, 2, 1], back_sign: [1.0, 1.0, -1.0], known: Some(1) },
    // The turn of -90 degrees about x: (O x) = (x0, x2, -x1).
    Signed { index: [0, 2, 1], sign: [1.0, 1.0, -1.0], back: [0, 2, 1], back_sign: [1.0, -1.0, 1.0], known: Some(2) },
];

impl Signed {
    /// The identity, O = 1.
    pub const IDENTITY: Signed = Signed { index: [0, 1, 2], sign: [1.0; 3], back: [0, 1, 2], back_sign: [1.0; 3], known: Some(0) };

    /// `o` as a signed permutation, if every entry is within [`SIGNED_TOLERANCE`] of 0 or +-1
    /// (one +-1 per row and column). The entries are then taken as exact: the chain's dynamics
    /// move by the rounding of O (a few 1e-17), and its q'' in its last bits.
    pub fn of(o: &M3) -> Option<Signed> {
        let mut index = [0; 3];
        let mut sign = [0.0; 3];
        let mut back = [usize::MAX; 3];
        let mut back_sign = [0.0; 3];
        for (r, row) in o.iter().enumerate() {
            let ones: usize = row.iter().filter(|x| (x.abs() - 1.0).abs() < SIGNED_TOLERANCE).count();
            let zeros: usize = row.iter().filter(|x| x.abs() < SIGNED_TOLERANCE).count();
            let c = row.iter().position(|x| (x.abs() - 1.0).abs() < SIGNED_TOLERANCE)?;
            if ones != 1 || zeros != 2 || back[c] != usize::MAX {
                return None;
            }
            (index[r], sign[r]) = (c, row[c].signum());
            (back[c], back_sign[c]) = (r, row[c].signum());
        }
        let known = KNOWN.iter().position(|k| (k.index, k.sign) == (index, sign));
        Some(Signed { index, sign, back, back_sign, known })
    }
}

/// A signed permutation as the ABA applies it: its rows' indices and signs, and those of O^T.
/// [`Signed`] holds them as data, for any of the 24; a [`Known`] one has them as constants, and
/// the compiler then makes each of its products a choice of registers and a negation (the same
/// bits: a product with +-1 is exact).
pub trait Permutation {
    /// Its indices and signs: a constant for a [`Known`] one, so that the products below fold.
    fn data(&self) -> Signed;

    /// O x.
    #[inline(always)]
    fn times(&self, x: V3) -> V3 {
        let Signed { index: i, sign: s, .. } = self.data();
        [s[0] * x[i[0]], s[1] * x[i[1]], s[2] * x[i[2]]]
    }

    /// O^T x.
    #[inline(always)]
    fn times_t(&self, x: V3) -> V3 {
        let Signed { back: i, back_sign: s, .. } = self.data();
        [s[0] * x[i[0]], s[1] * x[i[1]], s[2] * x[i[2]]]
    }

    /// O m O^T: (O m O^T)_rc = sign_r sign_c m_(index_r, index_c).
    #[inline(always)]
    fn sandwich(&self, m: &M3) -> M3 {
        let Signed { index: i, sign: s, .. } = self.data();
        matrix(|r, c| s[r] * s[c] * m[i[r]][i[c]])
    }
}

impl Permutation for Signed {
    #[inline(always)]
    fn data(&self) -> Signed {
        *self
    }
}

/// Entry `K` of [`KNOWN`], its indices and signs constants.
#[derive(Debug, Clone, Copy)]
pub struct Known<const K: usize>;

impl<const K: usize> Permutation for Known<K> {
    #[inline(always)]
    fn data(&self) -> Signed {
        KNOWN[K]
    }
}

/// `$body` with `$o` the permutation `$origin` (a `&Signed`): a [`Known`] one where it is one,
/// the data otherwise. Each arm is compiled apart; the branch goes the same way for a joint at
/// every evaluation.
macro_rules! by_permutation {
    ($origin:expr, |$o:ident| $body:expr) => {{
        let origin: &Signed = $origin;
        match origin.known {
            Some(0) => {
                let $o = &Known::<0>;
                $body
            }
            Some(1) => {
                let $o = &Known::<1>;
                $body
            }
            Some(2) => {
                let $o = &Known::<2>;
                $body
            }
            _ => {
                let $o = origin;
                $body
            }
        }
    }};
}

/// Rz(q) x for (sin q, cos q): x and y turned, z kept.
#[inline(always)]
pub fn turn_z(sin: f64, cos: f64, x: V3) -> V3 {
    [cos * x[0] - sin * x[1], sin * x[0] + cos * x[1], x[2]]
}

/// Rz(q)^T x.
#[inline(always)]
pub fn turn_z_t(sin: f64, cos: f64, x: V3) -> V3 {
    [cos * x[0] + sin * x[1], cos * x[1] - sin * x[0], x[2]]
}

/// A joint's placement as the articulated-body algorithm moves its quantities to the child's
/// frame and back (T-eq. 60): [`Frame`], R = O Rz(q) as one 3x3, for any chain, or
/// [`SignedFrame`], Rz(q) then O, for chains whose every O is a signed permutation.
pub trait JointFrame<'c>: Copy {
    /// What the frame needs of O_i besides the [`Folded`] joint: nothing for [`Frame`], which
    /// multiplies by `folded.origin`; the signed permutation for [`SignedFrame`].
    type Origin: 'c;
    /// The placement of `folded` at (sin q, cos q).
    fn at(folded: &'c Folded, origin: &'c Self::Origin, sin: f64, cos: f64) -> Self;
    /// A motion of the parent's frame in the child's: (R^T w, R^T (v + w x p)).
    fn motion_to_child(&self, m: Spatial) -> Spatial;
    /// A force of the child's frame in the parent's: (R n + p x R f, R f).
    fn force_to_parent(&self, f: Spatial) -> Spatial;
    /// X^T I^a X: the articulated inertia a joint passes, in the parent's frame.
    fn inertia_to_parent(&self, inertia: &Reduced) -> Articulated;
    /// The force and the articulated inertia a joint passes, both in the parent's frame: what
    /// the inward pass asks of a joint, at once.
    #[inline(always)]
    fn pass_to_parent(&self, f: Spatial, inertia: &Reduced) -> (Spatial, Articulated) {
        (self.force_to_parent(f), self.inertia_to_parent(inertia))
    }
}

/// A folded joint's moving frame in the previous one: x_parent = rotation x_child + translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub rotation: M3,
    pub translation: V3,
}

impl JointFrame<'_> for Frame {
    type Origin = ();

    #[inline(always)]
    fn at(folded: &Folded, _: &(), sin: f64, cos: f64) -> Frame {
        folded.frame(sin, cos)
    }

    #[inline(always)]
    fn motion_to_child(&self, m: Spatial) -> Spatial {
        let r = &self.rotation;
        Spatial { angular: mul_t(r, m.angular), linear: mul_t(r, add(m.linear, cross(m.angular, self.translation))) }
    }

    #[inline(always)]
    fn force_to_parent(&self, f: Spatial) -> Spatial {
        let linear = mul(&self.rotation, f.linear);
        Spatial { angular: add(mul(&self.rotation, f.angular), cross(self.translation, linear)), linear }
    }

    #[inline(always)]
    fn inertia_to_parent(&self, inertia: &Reduced) -> Articulated {
        inertia.to_parent(self)
    }
}

/// A joint's placement kept as its factors (T-eq. 77): R = O Rz(q) with O a signed
/// permutation, applied as Rz(q) (four products per vector) and then O (entries picked and
/// negated), translation p. O is the joint's own (a reference: the ABA makes a frame per joint
/// per evaluation, and O does not move).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedFrame<'c> {
    pub sin: f64,
    pub cos: f64,
    pub origin: &'c Signed,
    pub translation: V3,
    /// Which of p's entries are zero ([`Folded::along`]).
    pub along: Along,
}

impl SignedFrame<'_> {
    /// [`JointFrame::motion_to_child`] with O as `o`.
    #[inline(always)]
    fn motion_to_child_by(&self, o: &impl Permutation, m: Spatial) -> Spatial {
        let to_child = |x: V3| turn_z_t(self.sin, self.cos, o.times_t(x));
        Spatial { angular: to_child(m.angular), linear: to_child(add(m.linear, cross(m.angular, self.translation))) }
    }

    /// [`JointFrame::force_to_parent`] with O as `o`.
    #[inline(always)]
    fn force_to_parent_by(&self, o: &impl Permutation, f: Spatial) -> Spatial {
        let to_parent = |x: V3| o.times(turn_z(self.sin, self.cos, x));
        let linear = to_parent(f.linear);
        Spatial { angular: add(to_parent(f.angular), cross(self.translation, linear)), linear }
    }
}

impl<'c> JointFrame<'c> for SignedFrame<'c> {
    type Origin = Signed;

    #[inline(always)]
    fn at(folded: &'c Folded, origin: &'c Signed, sin: f64, cos: f64) -> SignedFrame<'c> {
        SignedFrame { sin, cos, origin, translation: folded.translation, along: folded.along }
    }

    #[inline(always)]
    fn motion_to_child(&self, m: Spatial) -> Spatial {
        by_permutation!(self.origin, |o| self.motion_to_child_by(o, m))
    }

    #[inline(always)]
    fn force_to_parent(&self, f: Spatial) -> Spatial {
        by_permutation!(self.origin, |o| self.force_to_parent_by(o, f))
    }

    #[inline(always)]
    fn inertia_to_parent(&self, inertia: &Reduced) -> Articulated {
        by_permutation!(self.origin, |o| inertia.to_parent_signed(self, o))
    }

    /// One choice of O's kind for both.
    #[inline(always)]
    fn pass_to_parent(&self, f: Spatial, inertia: &Reduced) -> (Spatial, Articulated) {
        by_permutation!(self.origin, |o| (self.force_to_parent_by(o, f), inertia.to_parent_signed(self, o)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turn_by_right_angles_is_a_signed_permutation_and_no_other_is() {
        let (c, s) = (core::f64::consts::FRAC_PI_2.cos(), core::f64::consts::FRAC_PI_2.sin());
        assert!(c != 0.0); // rounding: 6e-17
        let about_x = [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]];
        let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(Signed::of(&identity), Some(Signed::IDENTITY));
        let signed = Signed::of(&about_x).expect("a turn of 90 degrees about x");
        assert_eq!((signed.index, signed.sign, signed.known), ([0, 2, 1], [1.0, -1.0, 1.0], Some(1)));
        let x = [0.3, -0.7, 1.9];
        assert_eq!(signed.times(x), [0.3, -1.9, -0.7]);
        assert_eq!(signed.times_t(signed.times(x)), x);
        // O m O^T = (O^T)^T m O^T, by the general product.
        let exact = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]];
        let transposed: M3 = core::array::from_fn(|r| core::array::from_fn(|c| exact[c][r]));
        let m = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]];
        assert_eq!(signed.sandwich(&m), sandwich(&transposed, &m, &transposed));
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        assert_eq!(Signed::of(&[[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), None);
        // Two rows picking one entry: no permutation.
        assert_eq!(Signed::of(&[[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), None);
    }

    /// Each of [`KNOWN`] is what [`Signed::of`] makes of its matrix, and as a [`Known`] it
    /// gives the products of its data, bit for bit.
    #[test]
    fn a_known_permutation_gives_the_bits_of_its_data() {
        fn products(o: &impl Permutation, x: V3, m: &M3) -> (V3, V3, M3) {
            (o.times(x), o.times_t(x), o.sandwich(m))
        }
        let x = [0.3, -0.0, 1.9];
        // No NaN: the product of one with -1 is a NaN of either sign (x86's multiplication keeps
        // the sign, the compiler's negation flips it).
        let m = [[1.0, -2.5, 3.0], [4.0, 0.0, -6.0], [7.0, 8.5, f64::INFINITY]];
        let bits = |(a, b, c): (V3, V3, M3)| (a.map(f64::to_bits), b.map(f64::to_bits), c.map(|r| r.map(f64::to_bits)));
        for (k, known) in KNOWN.iter().enumerate() {
            let matrix: M3 = core::array::from_fn(|r| core::array::from_fn(|c| if known.index[r] == c { known.sign[r] } else { 0.0 }));
            assert_eq!(Signed::of(&matrix).as_ref(), Some(known), "{k}");
            assert_eq!(known.known, Some(k));
            // O^T O x = x.
            assert_eq!(known.times_t(known.times(x)), x, "{k}");
            let ours = match k {
                0 => products(&Known::<0>, x, &m),
                1 => products(&Known::<1>, x, &m),
                _ => products(&Known::<2>, x, &m),
            };
            assert_eq!(bits(ours), bits(products(known, x, &m)), "{k}");
        }
        // A signed permutation not among them is applied by its data.
        let about_y = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]];
        assert_eq!(Signed::of(&about_y).map(|o| o.known), Some(None));
    }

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
