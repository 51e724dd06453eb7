//! The one-link flexible-joint robot of paper eq. 1.
//!
//! ```text
//! M q'' + g(q) = tau + tau_ext,   g(q) = mgl sin q        (link side)
//! B th'' + tau = tau_m + tau_f                             (motor side)
//! tau = K (th - q) + D (th' - q')                          (joint torque)
//! ```

use crate::error::{positive, ConfigError};
use crate::lane::{sin, Lane};

/// State `x = (q, q', th, th')` in rad and rad/s (paper eq. 5).
pub type State = [f64; 4];

/// The state of `L` runs side by side.
pub type States<L> = [L; 4];

/// Physical parameters of the plant (paper Table 2 for the `paper` preset); `L` = f64 for one
/// run, a [`Lane`] of runs side by side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams<L = f64> {
    /// Link inertia M [kg m^2].
    pub m: L,
    /// Gravity coefficient mgl [N m]: g(q) = mgl sin q.
    pub mgl: L,
    /// Joint stiffness K [N m/rad].
    pub k: L,
    /// Joint damping D [N m s/rad].
    pub d: L,
    /// Motor inertia B [kg m^2].
    pub b: L,
}

impl PlantParams {
    /// The values of the paper's Table 2 (with the units of erratum E7).
    pub const PAPER: PlantParams = PlantParams { m: 0.441, mgl: 41.16, k: 100.0, d: 1.232, b: 0.55 };

    /// Checks every field: M, K, B > 0; D, mgl >= 0 (a horizontal or undamped joint is allowed).
    pub fn validated(self, prefix: Prefix) -> Result<Self, ConfigError> {
        positive(prefix.pick("plant.M", "model.M"), self.m)?;
        crate::error::non_negative(prefix.pick("plant.mgl", "model.mgl"), self.mgl)?;
        positive(prefix.pick("plant.K", "model.K"), self.k)?;
        crate::error::non_negative(prefix.pick("plant.D", "model.D"), self.d)?;
        positive(prefix.pick("plant.B", "model.B"), self.b)?;
        Ok(self)
    }


    /// Total mechanical energy 1/2 M q'^2 + 1/2 B th'^2 + 1/2 K (th - q)^2 + mgl (1 - cos q):
    /// conserved by the plant when D = 0 and no torque acts (T-eq. 2).
    pub fn energy(&self, x: &State) -> f64 {
        let spring = x[2] - x[0];
        0.5 * self.m * x[1] * x[1]
            + 0.5 * self.b * x[3] * x[3]
            + 0.5 * self.k * spring * spring
            + self.mgl * (1.0 - crate::math::cos(x[0]))
    }
}

impl<L: Lane> PlantParams<L> {
    /// The parameters of `lane(0)`, `lane(1)`, ... side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a PlantParams) -> Self {
        PlantParams {
            m: L::from_fn(|i| lane(i).m),
            mgl: L::from_fn(|i| lane(i).mgl),
            k: L::from_fn(|i| lane(i).k),
            d: L::from_fn(|i| lane(i).d),
            b: L::from_fn(|i| lane(i).b),
        }
    }

    /// Joint torque tau = K (th - q) + D (th' - q') (eq. 1).
    #[inline(always)]
    pub fn joint_torque(&self, x: &States<L>) -> L {
        self.k * (x[2] - x[0]) + self.d * (x[3] - x[1])
    }

    /// Gravity torque g(q) = mgl sin q (eq. 1).
    #[inline(always)]
    pub fn gravity(&self, q: L) -> L {
        self.mgl * sin(q)
    }

    /// State derivative of eq. 1 for motor torque `tau_m` and disturbances `tau_f`, `tau_ext`
    /// (as [`PlantRates::derivative`]; a loop makes its [`PlantRates`] once).
    #[inline(always)]
    pub fn derivative(&self, x: &States<L>, tau_m: L, tau_f: L, tau_ext: L) -> States<L> {
        self.rates().derivative(x, tau_m, tau_f, tau_ext)
    }

    /// The plant as the integrator evaluates it.
    #[inline(always)]
    pub fn rates(&self) -> PlantRates<L> {
        PlantRates { params: *self, inv_m: L::splat(1.0) / self.m, inv_b: L::splat(1.0) / self.b }
    }
}

/// Which scenario table a set of plant parameters came from, so errors name the right key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prefix {
    /// The physical plant (`[plant]`).
    Plant,
    /// The controller's nominal model (`[model]`).
    Model,
}

impl Prefix {
    fn pick(self, plant: &'static str, model: &'static str) -> &'static str {
        match self {
            Prefix::Plant => plant,
            Prefix::Model => model,
        }
    }
}

/// A plant as the loop integrates it: the state derivative for a motor torque and the two
/// disturbances, lane by lane (the one-link plant of eq. 1, [`PlantRates`], or a chain of
/// joints side by side, `chain::plant::ChainPlant`).
pub trait Dynamics<L: Lane>: Copy {
    fn derivative(&self, x: &States<L>, tau_m: L, tau_f: L, tau_ext: L) -> States<L>;
}

/// Eq. 1 solved for the accelerations, with 1/M and 1/B computed once: the divisions of every
/// RK4 stage become multiplications (a division costs several multiplications' time, and four
/// of them lie on each step's chain).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantRates<L = f64> {
    pub params: PlantParams<L>,
    /// 1/M [1/(kg m^2)].
    pub inv_m: L,
    /// 1/B [1/(kg m^2)].
    pub inv_b: L,
}

impl<L: Lane> Dynamics<L> for PlantRates<L> {
    /// x' = (q', (tau + tau_ext - g(q))/M, th', (tau_m + tau_f - tau)/B) (eq. 1).
    #[inline(always)]
    fn derivative(&self, x: &States<L>, tau_m: L, tau_f: L, tau_ext: L) -> States<L> {
        let p = &self.params;
        let tau = p.joint_torque(x);
        [x[1], (tau + tau_ext - p.gravity(x[0])) * self.inv_m, x[3], (tau_m + tau_f - tau) * self.inv_b]
    }
}
