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

/// How the switching input depends on sigma.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Switching {
    /// sign(sigma), the paper's choice (sign(0) = 0).
    Sign,
    /// sat(sigma/phi) with boundary-layer width phi > 0 [same unit as sigma].
    Sat { phi: f64 },
    /// Super-twisting with gains k1 [N m / sigma^(1/2)] and k2 [N m/s] (T-eq. 45).
    SuperTwisting { k1: f64, k2: f64 },
}

/// ISMC design parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsmcParams {
    /// Switching gain d_max [N m] (eq. 34); must exceed the matched disturbance at the reduced
    /// motor, (B0/B) |tau_f| (erratum E6).
    pub d_max: f64,
    pub switching: Switching,
}

/// The ISMC block: parameters and the nominal-model state z4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ismc {
    params: IsmcParams,
    b0: f64,
    ts: f64,
    z4: f64,
    /// Integral state v of the super-twisting law [N m].
    v: f64,
    started: bool,
}

/// What one ISMC step returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsmcOutput {
    pub u_d: f64,
    pub sigma: f64,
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
        Ok(Ismc { params, b0, ts, z4: 0.0, v: 0.0, started: false })
    }

    /// Forgets z and v; the next step sets z(t0) = x(t0), so sigma(t0) = 0.
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// sigma and the switching input u_d for the measured motor speed `dth`.
    #[inline(always)]
    pub fn switch(&mut self, dth: f64) -> IsmcOutput {
        if !self.started {
            self.z4 = dth;
            self.v = 0.0;
            self.started = true;
        }
        let sigma = (dth - self.z4) / self.b0;
        let u_d = match self.params.switching {
            Switching::Sign => -self.params.d_max * sign(sigma),
            Switching::Sat { phi } => -self.params.d_max * (sigma / phi).clamp(-1.0, 1.0),
            Switching::SuperTwisting { k1, k2 } => {
                let u_d = -k1 * crate::math::sqrt(sigma.abs()) * sign(sigma) + self.v;
                self.v -= self.ts * k2 * sign(sigma);
                u_d
            }
        };
        IsmcOutput { u_d, sigma }
    }

    /// Integrates the nominal model over the period: z4 += Ts (u_nominal - tau)/B0, with
    /// u_nominal = u0, or what the actuator applied less u_d when it saturated.
    #[inline(always)]
    pub fn advance(&mut self, u_nominal: f64, tau: f64) {
        self.z4 += self.ts * (u_nominal - tau) / self.b0;
    }

    /// [`Ismc::switch`] then [`Ismc::advance`] with u0, for an unsaturated actuator.
    #[inline(always)]
    pub fn step(&mut self, u0: f64, tau: f64, dth: f64) -> IsmcOutput {
        let out = self.switch(dth);
        self.advance(u0, tau);
        out
    }
}

/// sign with sign(0) = 0, so an exactly-on-surface state gets no switching input.
#[inline(always)]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}
