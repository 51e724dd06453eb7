//! The controller blocks and their composition.
//!
//! One file per block. The composite controller of the paper and its baselines are different
//! compositions chosen by [`ControllerConfig`] (DESIGN §3):
//! - proposed: link PD + DOB, IDA-PBC, ISMC;
//! - "IDA-PBC": link PD + DOB, IDA-PBC (no ISMC);
//! - "ISMC without DOB": link PD (+ gravity feed-forward), IDA-PBC, ISMC.
//! Motor inertia reduction (eq. 2) is always the last stage, followed by the actuator limit
//! where one is set.

pub mod dob;
pub mod gravity_ff;
pub mod idapbc;
pub mod inertia;
pub mod ismc;
pub mod link_pd;
pub mod saturation;

pub use dob::{Dob, DobInput, DobParams};
pub use gravity_ff::GravityFeedForward;
pub use idapbc::{IdaPbc, MotorLaw};
pub use inertia::InertiaReduction;
pub use ismc::{Ismc, IsmcParams, Switching};
pub use link_pd::LinkPd;
pub use saturation::Saturation;

use crate::error::{positive, ConfigError};
use crate::plant::{PlantParams, Prefix, State};
use crate::signal::Signal;

/// The measurement the controller reads each period: x = (q, q', th, th').
pub type Measurement = State;

/// Everything that selects and tunes a controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// Sample period Ts [s].
    pub ts: f64,
    /// The controller's nominal model of the plant.
    pub model: PlantParams,
    /// Desired (reduced) motor inertia B0 [kg m^2] (eq. 2).
    pub b0: f64,
    /// Link reference q_d(t) [rad].
    pub reference: Signal,
    pub link: LinkPd,
    pub dob: Option<DobParams>,
    pub gravity_ff: bool,
    pub motor: MotorLaw,
    pub ismc: Option<IsmcParams>,
    /// Actuator limit tau_max [N m], if any (T-eq. 44).
    pub tau_max: Option<f64>,
}

impl ControllerConfig {
    /// The paper's proposed composition as `scenarios/paper/proposed_both.toml` sets it: the
    /// model of Table 2, B0 and the eq. 27 and ISMC gains of the paper, the link PD and DOB of
    /// docs/tuning.md, q_d = 1 rad from t = 0 (the shared starting point of the tests and
    /// benchmarks, which change the fields they are about).
    pub fn paper_proposed(ts: f64) -> ControllerConfig {
        let step = crate::signal::Term { kind: crate::signal::TermKind::Step, amplitude: 1.0, omega: 0.0, phase: 0.0, t0: 0.0 };
        ControllerConfig {
            ts,
            model: PlantParams::PAPER,
            b0: 0.11,
            reference: Signal::new("reference.q_d", &[step]).expect("one step term"),
            link: LinkPd { kp: 1.0, kd: 0.3 },
            dob: Some(DobParams { order: 2, cutoff: 50.0, input: DobInput::Command }),
            gravity_ff: false,
            motor: MotorLaw::Paper { kp_prime: -10.0, kd: -5.0, kf: -5.0 },
            ismc: Some(IsmcParams { d_max: 110.0, switching: Switching::Sign }),
            tau_max: None,
        }
    }
}

/// Signals of one control period (all SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Link reference q_d [rad].
    pub q_d: f64,
    /// Motor reference th_d [rad] (eq. 10).
    pub th_d: f64,
    /// Joint torque from the measurement, nominal model [N m] (eq. 1).
    pub tau: f64,
    /// Nominal (IDA-PBC) input u0 [N m].
    pub u0: f64,
    /// Switching (ISMC) input u_d [N m].
    pub u_d: f64,
    /// Motor torque command tau_m [N m] (eq. 2).
    pub tau_m: f64,
    /// Switching function sigma = s^T G.
    pub sigma: f64,
    /// DOB disturbance estimate at the motor-angle input [rad].
    pub dhat: f64,
}

/// The composite controller: the blocks a [`ControllerConfig`] selects, with their states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    model: PlantParams,
    reference: Signal,
    link: LinkPd,
    dob: Option<Dob>,
    gravity_ff: Option<GravityFeedForward>,
    motor: IdaPbc,
    ismc: Option<Ismc>,
    inertia: InertiaReduction,
    saturation: Option<Saturation>,
}

impl Controller {
    /// Builds every selected block, checking its parameters; designs the DOB filters at Ts.
    pub fn new(config: &ControllerConfig) -> Result<Self, ConfigError> {
        let ts = positive("sim.Ts", config.ts)?;
        let model = config.model.validated(Prefix::Model)?;
        let b0 = positive("controller.B0", config.b0)?;
        let link = LinkPd::new(config.link.kp, config.link.kd)?;
        let dob = match &config.dob {
            Some(params) => Some(Dob::new(params, &model, ts)?),
            None => None,
        };
        let ismc = match config.ismc {
            Some(params) => Some(Ismc::new(params, b0, ts)?),
            None => None,
        };
        Ok(Controller {
            model,
            reference: config.reference,
            link,
            dob,
            gravity_ff: config.gravity_ff.then(|| GravityFeedForward::new(&model)),
            motor: IdaPbc::new(config.motor, b0, &model)?,
            ismc,
            inertia: InertiaReduction::new(model.b, b0)?,
            saturation: match config.tau_max {
                Some(tau_max) => Some(Saturation::new(tau_max)?),
                None => None,
            },
        })
    }

    /// Returns every block to its initial state; the next step is treated as t0.
    pub fn reset(&mut self) {
        if let Some(dob) = &mut self.dob {
            dob.reset();
        }
        if let Some(ismc) = &mut self.ismc {
            ismc.reset();
        }
    }

    /// The DOB block, if this composition has one.
    pub fn dob(&self) -> Option<&Dob> {
        self.dob.as_ref()
    }

    /// One control period at time `t` for measurement `x`; returns tau_m and every internal
    /// signal. Allocation-free.
    #[inline(always)]
    pub fn step(&mut self, t: f64, x: &Measurement) -> ControlOutput {
        let [q, dq, th, dth] = *x;
        let q_d = self.reference.value(t);
        let tau = self.model.joint_torque(x);
        let mut th_c = self.link.step(q_d, self.reference.derivative(t), q, dq);
        if let Some(ff) = &self.gravity_ff {
            th_c += ff.step(q_d);
        }
        let (th_d, dhat) = match &mut self.dob {
            Some(dob) => dob.step(th_c, q, th),
            None => (th_c, 0.0),
        };
        let u0 = self.motor.step(th_d, x);
        // One arm per composition of the last stages, so the common one (ISMC, no limit) is
        // ismc.step and eq. 2 with nothing in between (measured: about 4 ns per period).
        let (u_d, sigma, tau_m) = match (&mut self.ismc, &self.saturation) {
            (None, None) => (0.0, 0.0, self.inertia.step(u0, tau)),
            (Some(ismc), None) => {
                let out = ismc.step(u0, tau, dth);
                (out.u_d, out.sigma, self.inertia.step(u0 + out.u_d, tau))
            }
            (None, Some(limit)) => (0.0, 0.0, limit.step(self.inertia.step(u0, tau))),
            (Some(ismc), Some(limit)) => {
                let out = ismc.switch(dth);
                let command = self.inertia.step(u0 + out.u_d, tau);
                let tau_m = limit.step(command);
                // The nominal model gets what the actuator applied (T-eq. 44), so sigma does not
                // integrate the clipped part; unclipped, that is u0 itself.
                let u_nominal = if tau_m == command { u0 } else { self.inertia.input_for(tau_m, tau) - out.u_d };
                ismc.advance(u_nominal, tau);
                (out.u_d, out.sigma, tau_m)
            }
        };
        ControlOutput { q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat }
    }
}
