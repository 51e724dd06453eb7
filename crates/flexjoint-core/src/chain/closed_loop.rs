//! The closed loop of a chain: the loop of [`crate::sim::advance`], with the chain's joints
//! side by side as the lanes of [`JointLanes`] and the chain's plant ([`ChainPlant`]). Each
//! joint has its own controller (the composite controller of the paper, one per joint, with
//! that joint's gains and nominal model: the diagonal gain matrices of the vector form,
//! T-eqs. 69-71), reference and disturbances; the chain's dynamics couple them.

use super::plant::{ChainPlant, Transmission};
use super::{Chain, ChainError, MAX_JOINTS};
use crate::control::ControllerModel;
use crate::disturbance::SharedSines;
use crate::error::ConfigError;
use crate::friction::{Friction, NoFriction};
use crate::lane::{Lane, Wide};
use crate::plant::States;
use crate::run_spec::RunSpec;
use crate::sensor::{Ideal, Sense, SensorParams};
use super::sensors::JointSensors;
use crate::sim::{advance, Data, Divergence, Model, Recorder};

/// The joints of a chain side by side: lane i is joint i (lanes past n are padding).
pub type JointLanes = Wide<MAX_JOINTS>;

/// How a chain's run ended: periods recorded, and the joint and signal that left their bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainOutcome {
    pub steps: usize,
    pub divergence: Option<(usize, Divergence)>,
}

/// A chain's closed loop, ready to run: its [`Model`] and initial state. Running it takes a
/// stack frame of about 12 KiB in an optimised build and 1.8 MiB in a debug one (more than a
/// spawned thread's default 2 MiB leaves: docs/architecture.md, "Debug builds").
#[derive(Debug, Clone, Copy)]
pub struct ChainLoop {
    pub model: Model<JointLanes, ChainPlant<JointLanes>>,
    pub x0: States<JointLanes>,
    /// Control periods of the run.
    pub steps: usize,
    /// Start of each joint's metrics window [s].
    pub window_start: JointLanes,
    /// Each joint's motor friction (T-eq. 43), if any joint has one (the others: none).
    pub friction: Option<Friction<JointLanes>>,
    /// Each joint's sensor (T-eqs. 40-42), None for an exact measurement (`chain::sensors`).
    pub sensors: [Option<SensorParams>; MAX_JOINTS],
    n: usize,
}

/// The friction of a joint that has none, beside joints that have some: zero torque.
const NO_FRICTION: Friction = Friction { viscous: 0.0, coulomb: 0.0, speed: 1.0 };

/// What one joint's spec may not differ in from joint 0's: what the joints share.
fn shared_with_first(joint: usize, spec: &RunSpec, first: &RunSpec) -> Result<(), ChainError> {
    let at = |field, value, allowed| ChainError { joint, error: ConfigError { field, value, allowed } };
    if (spec.sim.ts, spec.sim.substeps, spec.sim.steps) != (first.sim.ts, first.sim.substeps, first.sim.steps) {
        return Err(at("sim.Ts", spec.sim.ts, "the time grid of joints[0]: the joints share [sim]"));
    }
    if spec.controller.gravity_ff {
        return Err(at("controller.gravity_ff", 1.0, "false: a chain's DOB takes gravity into its lumped disturbance"));
    }
    Ok(())
}

impl From<ConfigError> for ChainError {
    /// An error of joint 0's spec, or one every joint shares.
    fn from(error: ConfigError) -> Self {
        ChainError { joint: 0, error }
    }
}

impl ChainLoop {
    /// The loop of `chain` with one transmission and one run spec (controller, reference,
    /// disturbances, initial state; the time grid shared) per joint. The joints' controllers
    /// and disturbances must have one composition (the same blocks, laws and kinds of terms).
    pub fn new(chain: Chain, transmissions: &[Transmission], joints: &[RunSpec]) -> Result<Self, ChainError> {
        let n = chain.n();
        let plant = ChainPlant::new(chain, transmissions)?;
        if joints.len() != n {
            return Err(ConfigError { field: "joints", value: joints.len() as f64, allowed: "one run spec per joint" }.into());
        }
        let mut controllers: Vec<ControllerModel> = Vec::with_capacity(n);
        let mut disturbances: Vec<SharedSines> = Vec::with_capacity(n);
        for (i, spec) in joints.iter().enumerate() {
            let at = |error| ChainError { joint: i, error };
            shared_with_first(i, spec, &joints[0])?;
            spec.sim.validated().map_err(at)?;
            let controller = ControllerModel::new(&spec.controller).map_err(at)?;
            let sines = SharedSines::new(&spec.disturbances);
            if i > 0 && controller.shape() != controllers[0].shape() {
                return Err(at(ConfigError { field: "controller", value: i as f64, allowed: "the composition of joints[0] (the same blocks, laws and reference terms)" }));
            }
            if i > 0 && sines.shape() != disturbances.first().map(SharedSines::shape).expect("joint 0's") {
                return Err(at(ConfigError { field: "disturbance", value: i as f64, allowed: "the kinds of terms of joints[0]'s disturbances" }));
            }
            controllers.push(controller);
            disturbances.push(sines);
        }
        let lane = |i: usize| i.min(n - 1);
        let first = &joints[0];
        let model = Model {
            plant,
            controller: ControllerModel::stack(|i| &controllers[lane(i)]),
            disturbances: SharedSines::stack(|i| &disturbances[lane(i)]),
            ts: first.sim.ts,
            substeps: first.sim.substeps,
            max_abs: JointLanes::from_fn(|i| joints[lane(i)].sim.max_abs),
            joined: true,
        };
        // Padding joints start and stay at rest (their motors have 1/B = 0).
        let x0 = core::array::from_fn(|c| JointLanes::from_fn(|i| if i < n { joints[i].sim.x0[c] } else { 0.0 }));
        let window_start = JointLanes::from_fn(|i| joints[lane(i)].window_start);
        // A joint without friction (and every padding lane) gets zero coefficients: no torque.
        let frictions: Vec<Friction> = joints.iter().map(|j| j.friction_model().unwrap_or(NO_FRICTION)).collect();
        let any_friction = joints.iter().any(|j| j.friction_model().is_some());
        let friction = any_friction.then(|| Friction::stack(|i| frictions.get(i).unwrap_or(&NO_FRICTION)));
        let mut sensors = [None; MAX_JOINTS];
        for (i, (slot, spec)) in sensors.iter_mut().zip(joints).enumerate() {
            *slot = spec.sensor_model().map_err(|error| ChainError { joint: i, error })?.map(|_| spec.sensor);
        }
        JointSensors::new(&sensors)?;
        Ok(ChainLoop { model, x0, steps: first.sim.steps, window_start, friction, sensors, n })
    }

    /// Number of joints.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The loop at period 0: x0, the controllers at rest, the chain's joints live, the sensors
    /// at their start.
    pub fn start(&self) -> ChainData {
        let mut data = Data::start(self.x0);
        data.live = JointLanes::mask_from_fn(|i| i < self.n);
        let sensors = JointSensors::new(&self.sensors).expect("checked by ChainLoop::new");
        ChainData { data, sensors, divergence: None }
    }

    /// Runs the periods from `run.data.periods` up to `until` (at most the run's steps), or
    /// until a joint leaves its bounds, which stops them all and is kept in `run.divergence`.
    /// Advanced in pieces it gives the results of one run, bit for bit ([`crate::sim::advance`]).
    pub fn advance<R: Recorder<JointLanes>>(&self, run: &mut ChainData, recorder: &mut R, until: usize) {
        if run.divergence.is_some() {
            return;
        }
        let until = until.min(self.steps);
        let ChainData { data, sensors, divergence } = run;
        if sensors.is_ideal() {
            self.advance_with(data, &mut Ideal, recorder, until, divergence);
        } else {
            self.advance_with(data, sensors, recorder, until, divergence);
        }
    }

    /// [`ChainLoop::advance`] with the measurement `sensor`, with the joints' friction or none.
    fn advance_with<S: Sense<JointLanes>, R: Recorder<JointLanes>>(
        &self,
        data: &mut Data<JointLanes>,
        sensor: &mut S,
        recorder: &mut R,
        until: usize,
        divergence: &mut Option<(usize, Divergence)>,
    ) {
        let mut stopped = |joint: usize, _: usize, d: Divergence| {
            divergence.get_or_insert((joint, d));
        };
        match &self.friction {
            None => advance(&self.model, data, sensor, &NoFriction, recorder, until, &mut stopped),
            Some(friction) => advance(&self.model, data, sensor, friction, recorder, until, &mut stopped),
        }
    }

    /// Runs every period from x0, or until a joint leaves its bounds (which stops them all).
    pub fn run<R: Recorder<JointLanes>>(&self, recorder: &mut R) -> ChainOutcome {
        let mut run = self.start();
        self.advance(&mut run, recorder, self.steps);
        ChainOutcome { steps: run.data.periods, divergence: run.divergence }
    }
}

/// The mutable state of a chain's run: the loop's data, the joints' sensors and how the run
/// stopped, if it did.
#[derive(Debug, Clone)]
pub struct ChainData {
    pub data: Data<JointLanes>,
    sensors: JointSensors,
    /// The joint and signal that left their bounds, once one has.
    pub divergence: Option<(usize, Divergence)>,
}
