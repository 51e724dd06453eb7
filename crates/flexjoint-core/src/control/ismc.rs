//! Integral sliding mode control around the nominal law (eqs. 28-34).
//!
//! Nominal model z' = F(x) + G(x) u0 with z(t0) = x(t0) (eq. 30), s = x - z (eq. 29). With F
//! evaluated at the measured x only the th' row of s moves, so the switching function is
//! sigma = s^T G = (th' - z4)/B0 with z4' = (u0 - tau)/B0 (T-eq. 17). The switching input is
//! u_d = -d_max sign(sigma) (eq. 34), or -d_max sat(sigma/phi) with a boundary layer.
//! In sampled data z4 is integrated by forward Euler over the period, the same hold the
//! actuator applies to u0.

use crate::error::{positive, ConfigError};

/// How the switching input depends on sigma.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Switching {
    /// sign(sigma), the paper's choice (sign(0) = 0).
    Sign,
    /// sat(sigma/phi) with boundary-layer width phi > 0 [same unit as sigma].
    Sat { phi: f64 },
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
        if let Switching::Sat { phi } = params.switching {
            positive("controller.ismc.phi", phi)?;
        }
        Ok(Ismc { params, b0, ts, z4: 0.0, started: false })
    }

    /// Forgets z; the next step sets z(t0) = x(t0), so sigma(t0) = 0.
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// One period for nominal input `u0`, joint torque `tau` and measured motor speed `dth`.
    #[inline(always)]
    pub fn step(&mut self, u0: f64, tau: f64, dth: f64) -> IsmcOutput {
        if !self.started {
            self.z4 = dth;
            self.started = true;
        }
        let sigma = (dth - self.z4) / self.b0;
        let switch = match self.params.switching {
            Switching::Sign => sign(sigma),
            Switching::Sat { phi } => (sigma / phi).clamp(-1.0, 1.0),
        };
        self.z4 += self.ts * (u0 - tau) / self.b0;
        IsmcOutput { u_d: -self.params.d_max * switch, sigma }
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
