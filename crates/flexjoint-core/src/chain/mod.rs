//! A serial chain of n revolute joints: the link side of eq. 1 in its vector form,
//! M(q) q'' + C(q, q') q' + g(q) = tau + tau_ext (T-eq. 62), computed by the recursive
//! algorithms of rigid-body dynamics from a kinematic description of the links.
//!
//! - [`rnea`]: inverse dynamics M q'' + C q' + g (the recursive Newton-Euler algorithm);
//! - [`crba`]: the joint-space inertia matrix M(q) (the composite-rigid-body algorithm);
//! - [`aba`]: forward dynamics q'' for given torques (the articulated-body algorithm), which the
//!   plant integrates;
//! - [`batch`]: many runs of chains on every core;
//! - [`controller`]: the robot's fault-safe per-step controller, one per joint, for a loop of
//!   one's own.
//!
//! The description is URDF's: each joint's frame sits at `origin` (xyz, rpy) in the previous
//! joint's frame (the base frame for the first) and turns about `axis` by q_i; the link it moves
//! has its mass, centre of mass and inertia about the centre of mass in that frame. Pinocchio
//! reads the same description from URDF, and is the oracle of tests/test_chain_dynamics.py.
//! The joints' elasticity (K, D, B) is not here: it is the plant's ([`plant::ChainPlant`]).

pub mod aba;
pub mod articulated;
pub mod blocks;
#[cfg(feature = "std")]
pub mod batch;
#[cfg(feature = "std")]
pub mod closed_loop;
pub mod controller;
pub mod crba;
pub mod fold;
#[cfg(feature = "std")]
pub mod log;
pub mod plant;
pub mod rnea;
#[cfg(feature = "std")]
pub mod sensors;
pub mod spatial;

use core::fmt;

use nalgebra::{Matrix3, Vector3, Vector6};

use crate::error::ConfigError;
use crate::lane::Isa;
use crate::math::{cos, sin};
use fold::{axis_frame, Folded, Signed};
use spatial::{body_inertia, skew, Placement};

/// Most joints a chain has: the loop keeps a chain's joints side by side in a fixed array.
pub const MAX_JOINTS: usize = 8;

/// One joint of a chain and the link it moves, as a scenario gives them (URDF's joint origin
/// and axis, and the link's inertial).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSpec {
    /// Origin of this joint's frame in the previous joint's frame [m].
    pub origin_xyz: [f64; 3],
    /// Orientation of this joint's frame in the previous one [rad]: R = Rz(yaw) Ry(pitch) Rx(roll).
    pub origin_rpy: [f64; 3],
    /// Axis of rotation in this joint's frame (any length > 0; normalised).
    pub axis: [f64; 3],
    /// Mass of the link [kg].
    pub mass: f64,
    /// Centre of mass of the link in this joint's frame [m].
    pub com: [f64; 3],
    /// Inertia about the centre of mass, axes of this joint's frame [kg m^2]:
    /// ixx, iyy, izz, ixy, ixz, iyz.
    pub inertia: [f64; 6],
}

/// A bad value of one joint: the joint's index and the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainError {
    pub joint: usize,
    pub error: ConfigError,
}

impl fmt::Display for ChainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "joints[{}].{} = {}: allowed values are {}", self.joint, self.error.field, self.error.value, self.error.allowed)
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ChainError {}

/// One joint of a [`Chain`], checked and prepared: its fixed placement, unit axis and the
/// link's spatial inertia at the joint's origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    pub origin: Placement,
    pub axis: Vector3<f64>,
    /// [a]x and [a]x^2 of the axis, for the joint's rotation (Rodrigues' formula, T-eq. 63).
    axis_cross: Matrix3<f64>,
    axis_cross2: Matrix3<f64>,
    pub mass: f64,
    pub com: Vector3<f64>,
    /// Spatial inertia of the link at the joint's origin (T-eq. 61).
    pub inertia: nalgebra::Matrix6<f64>,
}

impl Joint {
    /// The placement of this joint's moving frame in the previous one at angle `q`:
    /// origin rotation times the rotation about the axis (T-eq. 63).
    #[inline(always)]
    pub fn placement(&self, q: f64) -> Placement {
        let turn = Matrix3::identity() + sin(q) * self.axis_cross + (1.0 - cos(q)) * self.axis_cross2;
        Placement { rotation: self.origin.rotation * turn, translation: self.origin.translation }
    }

    /// The joint's motion subspace S = (axis, 0).
    #[inline(always)]
    pub fn subspace(&self) -> Vector6<f64> {
        Vector6::new(self.axis.x, self.axis.y, self.axis.z, 0.0, 0.0, 0.0)
    }
}

/// A serial chain of `n <= MAX_JOINTS` revolute joints under gravity, immutable once built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    joints: [Joint; MAX_JOINTS],
    /// The joints in their folded frames (T-eq. 77), for the articulated-body algorithm.
    folded: [Folded; MAX_JOINTS],
    n: usize,
    /// The joints' O_i as signed permutations, where every one of them is one ([`Chain::signed`]);
    /// past `n`, the identity.
    signed_origins: Option<[Signed; MAX_JOINTS]>,
    /// The processor's vector instructions, found once: the ABA is compiled for them and
    /// computes its sines in them.
    isa: Isa,
    /// Gravity in the base frame [m/s^2].
    pub gravity: Vector3<f64>,
}

/// The rotation of URDF's rpy (T-eq. 63): Rz(yaw) Ry(pitch) Rx(roll), with the crate's sine.
fn rpy_rotation([roll, pitch, yaw]: [f64; 3]) -> Matrix3<f64> {
    let (sr, cr, sp, cp, sy, cy) = (sin(roll), cos(roll), sin(pitch), cos(pitch), sin(yaw), cos(yaw));
    let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
    let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
    rz * ry * rx
}

fn finite3(field: &'static str, v: [f64; 3]) -> Result<Vector3<f64>, ConfigError> {
    for x in v {
        crate::error::finite(field, x)?;
    }
    Ok(Vector3::from(v))
}

impl JointSpec {
    /// Checks every field and prepares the joint.
    fn prepared(&self) -> Result<Joint, ConfigError> {
        let translation = finite3("origin_xyz", self.origin_xyz)?;
        finite3("origin_rpy", self.origin_rpy)?;
        let axis = finite3("axis", self.axis)?;
        let length = crate::math::sqrt(axis.dot(&axis));
        if !(length > 0.0) {
            return Err(ConfigError { field: "axis", value: length, allowed: "vectors of finite length > 0 (the length shown)" });
        }
        let axis = axis / length;
        let mass = crate::error::positive("mass", self.mass)?;
        let com = finite3("com", self.com)?;
        let about_com = inertia_matrix(self.inertia)?;
        let axis_cross = skew(&axis);
        Ok(Joint {
            origin: Placement { rotation: rpy_rotation(self.origin_rpy), translation },
            axis,
            axis_cross,
            axis_cross2: axis_cross * axis_cross,
            mass,
            com,
            inertia: body_inertia(mass, &com, &about_com),
        })
    }
}

/// The symmetric matrix of (ixx, iyy, izz, ixy, ixz, iyz), which must be positive definite: its
/// leading minors > 0 (Sylvester's criterion).
fn inertia_matrix(i: [f64; 6]) -> Result<Matrix3<f64>, ConfigError> {
    for x in i {
        crate::error::finite("inertia", x)?;
    }
    let [xx, yy, zz, xy, xz, yz] = i;
    let m = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
    let minors = [xx, xx * yy - xy * xy, m.determinant()];
    match minors.iter().position(|&d| !(d > 0.0)) {
        None => Ok(m),
        Some(k) => Err(ConfigError {
            field: "inertia",
            value: minors[k],
            allowed: "positive-definite matrices (the leading minor shown must be > 0)",
        }),
    }
}

impl Chain {
    /// Checks and prepares the joints, base to tip. Errors name the joint and the field
    /// (`joints[2].mass = -1: ...`).
    pub fn new(joints: &[JointSpec], gravity: [f64; 3]) -> Result<Self, ChainError> {
        let at = |joint: usize, error: ConfigError| ChainError { joint, error };
        if joints.is_empty() || joints.len() > MAX_JOINTS {
            let error = ConfigError { field: "len", value: joints.len() as f64, allowed: "1 ..= 8 joints" };
            return Err(at(0, error));
        }
        let gravity = finite3("gravity", gravity).map_err(|e| at(0, e))?;
        let placeholder = JointSpec { origin_xyz: [0.0; 3], origin_rpy: [0.0; 3], axis: [0.0, 0.0, 1.0], mass: 1.0, com: [0.0; 3], inertia: [1.0, 1.0, 1.0, 0.0, 0.0, 0.0] };
        let mut prepared = [placeholder.prepared().expect("a valid joint"); MAX_JOINTS];
        for (i, spec) in joints.iter().enumerate() {
            prepared[i] = spec.prepared().map_err(|e| at(i, e))?;
        }
        let folded = folded(&prepared);
        let signed_origins = signed_permutations(&folded[..joints.len()]);
        Ok(Chain { joints: prepared, folded, n: joints.len(), signed_origins, isa: Isa::detect(), gravity })
    }

    /// Number of joints.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The joints, base to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints[..self.n]
    }

    /// Whether every joint's fixed rotation O_i is a signed permutation (T-eq. 77,
    /// [`fold::Signed`]): then the ABA applies it by picking and negating entries.
    pub fn signed(&self) -> bool {
        self.signed_origins.is_some()
    }

    /// The joints' O_i as signed permutations, if every one is one ([`Chain::signed`]): the
    /// ABA's [`fold::SignedFrame`]s refer to them.
    pub(crate) fn signed_origins(&self) -> Option<&[Signed; MAX_JOINTS]> {
        self.signed_origins.as_ref()
    }

    /// The vector instructions the ABA runs in, its sines too ([`crate::lane::sin_cos_8`]).
    pub(crate) fn isa(&self) -> Isa {
        self.isa
    }

    /// The joints in their folded frames (T-eq. 77), base to tip; past `n`, padding.
    pub fn folded(&self) -> &[Folded; MAX_JOINTS] {
        &self.folded
    }

    /// Each joint's moving frame in the previous one at configuration `q`.
    #[inline(always)]
    pub fn placements(&self, q: &[f64]) -> [Placement; MAX_JOINTS] {
        let mut out = [self.joints[0].origin; MAX_JOINTS];
        for (i, joint) in self.joints().iter().enumerate() {
            out[i] = joint.placement(q[i]);
        }
        out
    }

    /// Potential energy of the links in gravity, -sum_i m_i g . p_i(q) with p_i the centre of
    /// mass in the base frame (T-eq. 64); zero with every centre of mass at the base origin.
    pub fn potential_energy(&self, q: &[f64]) -> f64 {
        let (mut rotation, mut origin) = (Matrix3::identity(), Vector3::zeros());
        let mut energy = 0.0;
        for (joint, p) in self.joints().iter().zip(self.placements(q)) {
            origin += rotation * p.translation;
            rotation *= p.rotation;
            energy -= joint.mass * self.gravity.dot(&(origin + rotation * joint.com));
        }
        energy
    }
}

/// Each joint folded with its own axis frame and its parent's (T-eq. 77); the base's is 1.
fn folded(joints: &[Joint; MAX_JOINTS]) -> [Folded; MAX_JOINTS] {
    let frames: [_; MAX_JOINTS] = core::array::from_fn(|i| axis_frame(&joints[i].axis));
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    core::array::from_fn(|i| Folded::new(&joints[i], &frames[i], if i > 0 { &frames[i - 1] } else { &identity }))
}

/// Each joint's O_i as a signed permutation ([`Signed::of`]), if every one is one; the identity
/// past the joints.
fn signed_permutations(folded: &[Folded]) -> Option<[Signed; MAX_JOINTS]> {
    let mut origins = [Signed::IDENTITY; MAX_JOINTS];
    for (origin, joint) in origins.iter_mut().zip(folded) {
        *origin = Signed::of(&joint.origin)?;
    }
    Some(origins)
}

/// The values of a chain's joints in a fixed array (joints past `n` are zero).
pub type Joints = [f64; MAX_JOINTS];
