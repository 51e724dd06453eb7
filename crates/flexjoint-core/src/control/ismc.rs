//! Integral sliding mode control around the nominal law (eqs. 28-34).
//!
//! Nominal model z' = F(x) + G(x) u0 with z(t0) = x(t0) (eq. 30), s = x - z (eq. 29). With F
//! evaluated at the measured x only the th' row of s moves, so the switching function is
//! sigma = s^T G = (th' - z4)/B0 with z4' = (u0 - tau)/B0 (T-eq. 17). The switching input is
//! u_d = -d_max sign(sigma) (eq. 34), or -d_max sat(sigma/phi) with a boundary layer, or the
//! second-order super-twisting law u_d = -k1 |sigma|^(1/2) sign(sigma) + v, v' = -k2 sign(sigma)
//! (T-eq. 45), whose u_d is continuous. In sampled data z4 and v are integrated by forward Euler
//! over the period, the same hold the actuator applies to u0.
//!
//! A period is two calls: [`Ismc::switch`] (sigma and u_d from the measurement) and
//! [`Ismc::advance`] (z4 with the nominal input the actuator really applied, so an actuator
//! limit does not wind sigma up; T-eq. 44).

use crate::error::{positive, ConfigError};
use crate::lane::Lane;

/// How the switching input depends on sigma.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Switching<L = f64> {
    /// sign(sigma), the paper's choice (sign(0) = 0).
    Sign,
    /// sat(sigma/phi) with boundary-layer width phi > 0 [same unit as sigma].
    Sat { phi: L },
    /// Super-twisting with gains k1 [N m / sigma^(1/2)] and k2 [N m/s] (T-eq. 45).
    SuperTwisting { k1: L, k2: L },
}

/// ISMC design parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsmcParams<L = f64> {
    /// Switching gain d_max [N m] (eq. 34); must exceed the matched disturbance at the reduced
    /// motor, (B0/B) |tau_f| (erratum E6).
    pub d_max: L,
    pub switching: Switching<L>,
}

/// The ISMC block's parameters (its state is an [`IsmcState`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ismc<L = f64> {
    params: IsmcParams<L>,
    b0: L,
    ts: L,
}

/// The nominal-model state z4 and the super-twisting integral v.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsmcState<L = f64> {
    z4: L,
    /// Integral state v of the super-twisting law [N m].
    v: L,
    started: bool,
}

impl<L: Lane> Default for IsmcState<L> {
    fn default() -> Self {
        IsmcState { z4: L::splat(0.0), v: L::splat(0.0), started: false }
    }
}

impl<L: Lane> IsmcState<L> {
    /// Forgets z and v; the next step sets z(t0) = x(t0), so sigma(t0) = 0.
    pub fn reset(&mut self) {
        self.started = false;
    }
}

/// What one ISMC step returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsmcOutput<L = f64> {
    pub u_d: L,
    pub sigma: L,
}

impl Ismc {
    pub fn new(params: IsmcParams, b0: f64, ts: f64) -> Result<Self, ConfigError> {
        crate::error::non_negative("controller.ismc.d_max", params.d_max)?;
        match params.switching {
            Switching::Sign => {}
            Switching::Sat { phi } => {
                positive("controller.ismc.phi", phi)?;
            }
            Switching::SuperTwisting { k1, k2 } => {
                crate::error::non_negative("controller.ismc.k1", k1)?;
                crate::error::non_negative("controller.ismc.k2", k2)?;
            }
        }
        Ok(Ismc { params, b0, ts })
    }
}

impl<L: Lane> Ismc<L> {
    /// The blocks of `lane(0)`, `lane(1)`, ... (one switching law) side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a Ismc + Copy) -> Self {
        let of = |f: fn(&Ismc) -> f64| L::from_fn(|i| f(lane(i)));
        let switching = match lane(0).params.switching {
            Switching::Sign => Switching::Sign,
            Switching::Sat { .. } => Switching::Sat {
                phi: of(|m| if let Switching::Sat { phi } = m.params.switching { phi } else { f64::NAN }),
            },
            Switching::SuperTwisting { .. } => Switching::SuperTwisting {
                k1: of(|m| if let Switching::SuperTwisting { k1, .. } = m.params.switching { k1 } else { f64::NAN }),
                k2: of(|m| if let Switching::SuperTwisting { k2, .. } = m.params.switching { k2 } else { f64::NAN }),
            },
        };
        Ismc { params: IsmcParams { d_max: of(|m| m.params.d_max), switching }, b0: of(|m| m.b0), ts: of(|m| m.ts) }
    }

    /// The switching law's kind, for grouping runs that step side by side.
    pub fn switching_kind(&self) -> u8 {
        match self.params.switching {
            Switching::Sign => 0,
            Switching::Sat { .. } => 1,
            Switching::SuperTwisting { .. } => 2,
        }
    }

    /// sigma and the switching input u_d for the measured motor speed `dth`.
    #[inline(always)]
    pub fn switch(&self, state: &mut IsmcState<L>, dth: L) -> IsmcOutput<L> {
        if !state.started {
            state.z4 = dth;
            state.v = L::splat(0.0);
            state.started = true;
        }
        let sigma = (dth - state.z4) / self.b0;
        let d_max = self.params.d_max;
        let u_d = match self.params.switching {
            Switching::Sign => -d_max * sigma.signum0(),
            Switching::Sat { phi } => -d_max * (sigma / phi).clamp(L::splat(-1.0), L::splat(1.0)),
            Switching::SuperTwisting { k1, k2 } => {
                let u_d = -k1 * sigma.abs().sqrt() * sigma.signum0() + state.v;
                state.v -= self.ts * k2 * sigma.signum0();
                u_d
            }
        };
        IsmcOutput { u_d, sigma }
    }

    /// Integrates the nominal model over the period: z4 += Ts (u_nominal - tau)/B0, with
    /// u_nominal = u0, or what the actuator applied less u_d when it saturated.
    #[inline(always)]
    pub fn advance(&self, state: &mut IsmcState<L>, u_nominal: L, tau: L) {
        state.z4 += self.ts * (u_nominal - tau) / self.b0;
    }

    /// [`Ismc::switch`] then [`Ismc::advance`] with u0, for an unsaturated actuator.
    #[inline(always)]
    pub fn step(&self, state: &mut IsmcState<L>, u0: L, tau: L, dth: L) -> IsmcOutput<L> {
        let out = self.switch(state, dth);
        self.advance(state, u0, tau);
        out
    }
}
