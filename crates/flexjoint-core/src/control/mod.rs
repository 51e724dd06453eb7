//! The controller blocks and their composition.
//!
//! One file per block. The composite controller of the paper and its baselines are different
//! compositions chosen by [`ControllerConfig`] (DESIGN §3):
//! - proposed: link PD + DOB, IDA-PBC, ISMC;
//! - "IDA-PBC": link PD + DOB, IDA-PBC (no ISMC);
//! - "ISMC without DOB": link PD (+ gravity feed-forward), IDA-PBC, ISMC.
//! Motor inertia reduction (eq. 2) is always the last stage, followed by the actuator limit
//! where one is set.
//!
//! [`GuardedController`] (guard.rs) wraps the composite controller for the per-step API: bad
//! measurements and times become a [`FaultStatus`] and a safe torque. The simulation loop calls
//! [`Controller::step`] directly.

pub mod conditioned_reference;
pub mod dob;
pub mod gravity_ff;
pub mod guard;
pub mod idapbc;
pub mod inertia;
pub mod ismc;
pub mod link_pd;
pub mod saturation;

pub use conditioned_reference::ConditionedReference;
pub use dob::{Dob, DobInput, DobParams};
pub use gravity_ff::GravityFeedForward;
pub use guard::{FaultPolicy, FaultStatus, GuardParams, GuardedController, GuardedOutput};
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
    /// How fast the realisable reference approaches q_d after the limit clipped [rad/s]
    /// (T-eq. 50); used only with `tau_max`.
    pub reference_rate: f64,
}

impl ControllerConfig {
    /// The paper's proposed composition as `scenarios/paper/proposed_both.toml` sets it: the
    /// model of Table 2, B0 and the eq. 27 and ISMC gains of the paper, the link PD and DOB of
    /// docs/tuning.md, q_d = 1 rad from t = 0 (the shared starting point of the tests and
    /// benchmarks, which change the fields they are about).
    pub fn paper_proposed(ts: f64) -> ControllerConfig {
        let step = crate::signal::Term::level(crate::signal::TermKind::Step, 1.0);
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
            reference_rate: 2.0,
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

/// The block states of a [`Controller`], without the parameters (about 200 bytes of the
/// controller's 1920): what one step changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BlockStates {
    dob: Option<dob::DobState>,
    ismc: Option<Ismc>,
    conditioned: ConditionedReference,
}

/// The signals of one period that the actuator-limit stage needs.
#[derive(Debug, Clone, Copy)]
struct Period {
    u0: f64,
    tau: f64,
    dth: f64,
    th_c: f64,
    th_d: f64,
    dhat: f64,
    q_r: f64,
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
    conditioned: ConditionedReference,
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
            conditioned: ConditionedReference::new(config.reference_rate, ts)?,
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
        self.conditioned.reset();
    }

    /// What [`Controller::step`] changes (the block states, not their parameters): a small
    /// copy that [`Controller::restore`] returns to, for a step to be undone.
    #[inline(always)]
    pub(crate) fn states(&self) -> BlockStates {
        BlockStates { dob: self.dob.as_ref().map(Dob::state), ismc: self.ismc, conditioned: self.conditioned }
    }

    /// Back to the block states of [`Controller::states`].
    pub(crate) fn restore(&mut self, states: &BlockStates) {
        if let (Some(dob), Some(state)) = (&mut self.dob, &states.dob) {
            dob.restore(state);
        }
        self.ismc = states.ismc;
        self.conditioned = states.conditioned;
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
        let dq_d = self.reference.derivative(t);
        let tau = self.model.joint_torque(x);
        // Under an actuator limit the link law works from the realisable reference (T-eq. 50),
        // which is q_d itself until the limit clips.
        let (q_r, dq_r) = match self.saturation {
            Some(_) => self.conditioned.reference(q_d, dq_d),
            None => (q_d, dq_d),
        };
        let th_c = self.link_command(q_r, dq_r, q, dq);
        let (th_d, dhat) = match &mut self.dob {
            Some(dob) => dob.step(th_c, q, th),
            None => (th_c, 0.0),
        };
        let u0 = self.motor.step(th_d, x);
        let (u_d, sigma, tau_m) = match self.saturation {
            None => match &mut self.ismc {
                None => (0.0, 0.0, self.inertia.step(u0, tau)),
                Some(ismc) => {
                    let out = ismc.step(u0, tau, dth);
                    (out.u_d, out.sigma, self.inertia.step(u0 + out.u_d, tau))
                }
            },
            Some(limit) => self.limited(&limit, Period { u0, tau, dth, th_c, th_d, dhat, q_r }),
        };
        ControlOutput { q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat }
    }

    /// The link law's motor-angle command th_c (T-eq. 6), with the gravity feed-forward
    /// (T-eq. 8) where it is on.
    #[inline(always)]
    fn link_command(&self, q_d: f64, dq_d: f64, q: f64, dq: f64) -> f64 {
        let th_c = self.link.step(q_d, dq_d, q, dq);
        match &self.gravity_ff {
            Some(ff) => th_c + ff.step(q_d),
            None => th_c,
        }
    }

    /// The reference q_r that makes the link law give `th_c_applied`, when `q_r` gave `th_c`:
    /// T-eq. 6 is affine in q_r with slope 1 + k_p (the feed-forward's slope left out).
    #[inline(always)]
    fn realised_reference(&self, th_c_applied: f64, th_c: f64, q_r: f64) -> f64 {
        q_r + (th_c_applied - th_c) / (1.0 + self.link.kp)
    }

    /// The last stages under an actuator limit, with every loop conditioned on the torque the
    /// actuator applies (T-eq. 49): the ISMC's nominal model integrates the applied u0
    /// (T-eq. 44); the DOB, fed the command, is given the motor reference that this torque
    /// realises; and the realisable reference of the link law is reset to the one that gives it
    /// (T-eq. 50). None of them integrates what the actuator could not do. Unclipped, and with
    /// q_r caught up with q_d, this is the unlimited step. Returns (u_d, sigma, tau_m).
    #[inline(never)] // out of the unlimited step's code, which stays as it was (measured)
    fn limited(&mut self, limit: &Saturation, p: Period) -> (f64, f64, f64) {
        let (u_d, sigma) = match &mut self.ismc {
            Some(ismc) => {
                let out = ismc.switch(p.dth);
                (out.u_d, out.sigma)
            }
            None => (0.0, 0.0),
        };
        let command = self.inertia.step(p.u0 + u_d, p.tau);
        let tau_m = limit.step(command);
        if tau_m == command {
            if let Some(ismc) = &mut self.ismc {
                ismc.advance(p.u0, p.tau);
            }
            self.conditioned.unclipped(p.q_r);
            return (u_d, sigma, tau_m);
        }
        let u0_applied = self.inertia.input_for(tau_m, p.tau) - u_d;
        if let Some(ismc) = &mut self.ismc {
            ismc.advance(u0_applied, p.tau);
        }
        let gain = self.motor.reference_gain();
        let th_d_applied = if gain == 0.0 { p.th_d } else { p.th_d + (u0_applied - p.u0) / gain };
        if let Some(dob) = &mut self.dob {
            dob.condition(p.th_d, th_d_applied);
        }
        self.conditioned.clipped(self.realised_reference(th_d_applied + p.dhat, p.th_c, p.q_r));
        (u_d, sigma, tau_m)
    }
}
