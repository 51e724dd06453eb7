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
//! The blocks are written once over a [`Lane`]: `f64` for one run, several runs side by side
//! for a batch. Their parameters (the model, immutable) and their states (the data of a run)
//! are apart: [`ControllerModel::step`] reads the one and changes the other, and
//! [`Controller`] keeps both for the per-step API.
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

pub use conditioned_reference::{ConditionedReference, ReferenceState};
pub use dob::{Dob, DobInput, DobParams, DobState};
pub use gravity_ff::GravityFeedForward;
pub use guard::{FaultPolicy, FaultStatus, GuardParams, GuardedController, GuardedOutput};
pub use idapbc::{IdaPbc, MotorLaw};
pub use inertia::InertiaReduction;
pub use ismc::{Ismc, IsmcParams, IsmcState, Switching};
pub use link_pd::LinkPd;
pub use saturation::Saturation;

use crate::error::{positive, ConfigError};
use crate::lane::Lane;
use crate::plant::{PlantParams, Prefix, State, States};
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
pub struct ControlOutput<L = f64> {
    /// Link reference q_d [rad].
    pub q_d: L,
    /// Motor reference th_d [rad] (eq. 10).
    pub th_d: L,
    /// Joint torque from the measurement, nominal model [N m] (eq. 1).
    pub tau: L,
    /// Nominal (IDA-PBC) input u0 [N m].
    pub u0: L,
    /// Switching (ISMC) input u_d [N m].
    pub u_d: L,
    /// Motor torque command tau_m [N m] (eq. 2).
    pub tau_m: L,
    /// Switching function sigma = s^T G.
    pub sigma: L,
    /// DOB disturbance estimate at the motor-angle input [rad].
    pub dhat: L,
}

/// The block states of a controller, without the parameters: what one step changes. A block
/// the composition leaves out keeps its state at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerState<L: Lane = f64> {
    dob: DobState<L>,
    ismc: IsmcState<L>,
    conditioned: ReferenceState<L>,
}

impl<L: Lane> Default for ControllerState<L> {
    fn default() -> Self {
        ControllerState { dob: DobState::default(), ismc: IsmcState::default(), conditioned: ReferenceState::default() }
    }
}

impl<L: Lane> ControllerState<L> {
    /// Returns every block to its initial state; the next step is treated as t0.
    pub fn reset(&mut self) {
        self.dob.reset();
        self.ismc.reset();
        self.conditioned = ReferenceState::default();
    }
}

/// The signals of one period that the actuator-limit stage needs.
#[derive(Debug, Clone, Copy)]
struct Period<L> {
    u0: L,
    tau: L,
    dth: L,
    th_c: L,
    th_d: L,
    dhat: L,
    q_r: L,
}

/// The composite controller's blocks and parameters, immutable once built: the model half of a
/// controller (its states are a [`ControllerState`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerModel<L = f64> {
    model: PlantParams<L>,
    reference: Signal<L>,
    link: LinkPd<L>,
    dob: Option<Dob<L>>,
    gravity_ff: Option<GravityFeedForward<L>>,
    motor: IdaPbc<L>,
    ismc: Option<Ismc<L>>,
    inertia: InertiaReduction<L>,
    saturation: Option<Saturation<L>>,
    conditioned: ConditionedReference<L>,
}

/// What must agree for controllers to step side by side: which blocks there are, the DOB's
/// order and input, the motor law, the switching law and the reference's term kinds.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ControllerShape {
    dob: Option<(usize, DobInput)>,
    gravity_ff: bool,
    paper_law: bool,
    ismc: Option<u8>,
    saturation: bool,
    reference: [Option<crate::signal::TermKind>; crate::signal::MAX_TERMS],
}

impl ControllerModel {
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
        Ok(ControllerModel {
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

    /// What must agree for this controller to step side by side with another.
    pub fn shape(&self) -> ControllerShape {
        let mut reference = [None; crate::signal::MAX_TERMS];
        for (kind, term) in reference.iter_mut().zip(self.reference.shape()) {
            *kind = Some(term);
        }
        ControllerShape {
            dob: self.dob.as_ref().map(Dob::shape),
            gravity_ff: self.gravity_ff.is_some(),
            paper_law: self.motor.is_paper_law(),
            ismc: self.ismc.as_ref().map(Ismc::switching_kind),
            saturation: self.saturation.is_some(),
            reference,
        }
    }
}

impl<L: Lane> ControllerModel<L> {
    /// The controllers `lane(0)`, `lane(1)`, ... (all of one [`ControllerShape`]) side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a ControllerModel + Copy) -> Self {
        let first = lane(0);
        ControllerModel {
            model: PlantParams::stack(|i| &lane(i).model),
            reference: Signal::stack(move |i| &lane(i).reference),
            link: LinkPd::stack(|i| &lane(i).link),
            dob: first.dob.as_ref().map(|_| Dob::stack(move |i| lane(i).dob.as_ref().expect("one shape"))),
            gravity_ff: first.gravity_ff.as_ref().map(|_| GravityFeedForward::new(&PlantParams::stack(|i| &lane(i).model))),
            motor: IdaPbc::stack(move |i| &lane(i).motor),
            ismc: first.ismc.as_ref().map(|_| Ismc::stack(move |i| lane(i).ismc.as_ref().expect("one shape"))),
            inertia: InertiaReduction::stack(|i| &lane(i).inertia),
            saturation: first.saturation.as_ref().map(|_| Saturation::stack(|i| lane(i).saturation.as_ref().expect("one shape"))),
            conditioned: ConditionedReference::stack(|i| &lane(i).conditioned),
        }
    }

    /// The DOB block, if this composition has one.
    pub fn dob(&self) -> Option<&Dob<L>> {
        self.dob.as_ref()
    }

    /// One control period at time `t` for measurement `x`: changes `state`, returns tau_m and
    /// every internal signal. Allocation-free.
    #[inline(always)]
    pub fn step(&self, state: &mut ControllerState<L>, t: f64, x: &States<L>) -> ControlOutput<L> {
        let [q, dq, th, dth] = *x;
        let q_d = self.reference.value_lanes(t);
        let dq_d = self.reference.derivative_lanes(t);
        let tau = self.model.joint_torque(x);
        // Under an actuator limit the link law works from the realisable reference (T-eq. 50),
        // which is q_d itself until the limit clips.
        let (q_r, dq_r) = match self.saturation {
            Some(_) => self.conditioned.reference(&mut state.conditioned, q_d, dq_d),
            None => (q_d, dq_d),
        };
        let th_c = self.link_command(q_r, dq_r, q, dq);
        let (th_d, dhat) = match &self.dob {
            Some(dob) => dob.step(&mut state.dob, th_c, q, th),
            None => (th_c, L::splat(0.0)),
        };
        let u0 = self.motor.step(th_d, x);
        let zero = L::splat(0.0);
        let (u_d, sigma, tau_m) = match self.saturation {
            None => match &self.ismc {
                None => (zero, zero, self.inertia.step(u0, tau)),
                Some(ismc) => {
                    let out = ismc.step(&mut state.ismc, u0, tau, dth);
                    (out.u_d, out.sigma, self.inertia.step(u0 + out.u_d, tau))
                }
            },
            Some(limit) => {
                let p = Period { u0, tau, dth, th_c, th_d, dhat, q_r };
                if L::NEEDS_INLINING {
                    self.limited(state, &limit, p)
                } else {
                    self.limited_out_of_line(state, &limit, p)
                }
            }
        };
        ControlOutput { q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat }
    }

    /// The link law's motor-angle command th_c (T-eq. 6), with the gravity feed-forward
    /// (T-eq. 8) where it is on.
    #[inline(always)]
    fn link_command(&self, q_d: L, dq_d: L, q: L, dq: L) -> L {
        let th_c = self.link.step(q_d, dq_d, q, dq);
        match &self.gravity_ff {
            Some(ff) => th_c + ff.step(q_d),
            None => th_c,
        }
    }

    /// The reference q_r that makes the link law give `th_c_applied`, when `q_r` gave `th_c`:
    /// T-eq. 6 is affine in q_r with slope 1 + k_p (the feed-forward's slope left out).
    #[inline(always)]
    fn realised_reference(&self, th_c_applied: L, th_c: L, q_r: L) -> L {
        q_r + (th_c_applied - th_c) / (L::splat(1.0) + self.link.kp)
    }

    /// [`Self::limited`] as a call of its own, out of the unlimited step (docs/performance.md,
    /// "Measured design decisions"); not for [`Lane::NEEDS_INLINING`] lanes.
    #[inline(never)]
    fn limited_out_of_line(&self, state: &mut ControllerState<L>, limit: &Saturation<L>, p: Period<L>) -> (L, L, L) {
        self.limited(state, limit, p)
    }

    /// The last stages under an actuator limit, with every loop conditioned on the torque the
    /// actuator applies (T-eq. 49): the ISMC's nominal model integrates the applied u0
    /// (T-eq. 44); the DOB, fed the command, is given the motor reference that this torque
    /// realises; and the realisable reference of the link law is reset to the one that gives it
    /// (T-eq. 50). None of them integrates what the actuator could not do. Unclipped, and with
    /// q_r caught up with q_d, this is the unlimited step. Lanes that did not clip take the
    /// unclipped values. Returns (u_d, sigma, tau_m).
    #[inline(always)]
    fn limited(&self, state: &mut ControllerState<L>, limit: &Saturation<L>, p: Period<L>) -> (L, L, L) {
        let (u_d, sigma) = match &self.ismc {
            Some(ismc) => {
                let out = ismc.switch(&mut state.ismc, p.dth);
                (out.u_d, out.sigma)
            }
            None => (L::splat(0.0), L::splat(0.0)),
        };
        let command = self.inertia.step(p.u0 + u_d, p.tau);
        let tau_m = limit.step(command);
        // A NaN command counts as clipped, as it did not come through the limit unchanged.
        let clipped = !tau_m.eq(command);
        if !L::any(clipped) {
            if let Some(ismc) = &self.ismc {
                ismc.advance(&mut state.ismc, p.u0, p.tau);
            }
            self.conditioned.unclipped(&mut state.conditioned, p.q_r);
            return (u_d, sigma, tau_m);
        }
        let u0_applied = L::select(clipped, self.inertia.input_for(tau_m, p.tau) - u_d, p.u0);
        if let Some(ismc) = &self.ismc {
            ismc.advance(&mut state.ismc, u0_applied, p.tau);
        }
        let gain = self.motor.reference_gain();
        let th_d_applied = L::select(gain.eq(L::splat(0.0)), p.th_d, p.th_d + (u0_applied - p.u0) / gain);
        if let Some(dob) = &self.dob {
            dob.condition(&mut state.dob, clipped, p.th_d, th_d_applied);
        }
        let realised = self.realised_reference(th_d_applied + p.dhat, p.th_c, p.q_r);
        self.conditioned.record(&mut state.conditioned, clipped, p.q_r, realised);
        (u_d, sigma, tau_m)
    }
}

/// The composite controller: the blocks a [`ControllerConfig`] selects and their states (one
/// run, or lanes of runs side by side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller<L: Lane = f64> {
    model: ControllerModel<L>,
    state: ControllerState<L>,
}

impl Controller {
    /// Builds every selected block, checking its parameters; designs the DOB filters at Ts.
    pub fn new(config: &ControllerConfig) -> Result<Self, ConfigError> {
        Ok(Controller { model: ControllerModel::new(config)?, state: ControllerState::default() })
    }
}

impl<L: Lane> Controller<L> {
    /// Returns every block to its initial state; the next step is treated as t0.
    pub fn reset(&mut self) {
        self.state.reset();
    }

    /// The parameters and blocks (immutable).
    pub fn model(&self) -> &ControllerModel<L> {
        &self.model
    }

    /// What [`Controller::step`] changes (the block states, not their parameters): a small
    /// copy that [`Controller::restore`] returns to, for a step to be undone.
    #[inline(always)]
    pub fn states(&self) -> ControllerState<L> {
        self.state
    }

    /// Back to the block states of [`Controller::states`].
    pub fn restore(&mut self, states: &ControllerState<L>) {
        self.state = *states;
    }

    /// The DOB block, if this composition has one.
    pub fn dob(&self) -> Option<&Dob<L>> {
        self.model.dob()
    }

    /// One control period at time `t` for measurement `x`; returns tau_m and every internal
    /// signal. Allocation-free.
    #[inline(always)]
    pub fn step(&mut self, t: f64, x: &States<L>) -> ControlOutput<L> {
        self.model.step(&mut self.state, t, x)
    }
}
