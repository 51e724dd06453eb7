//! The sampled-data loop: controller at Ts, zero-order hold on tau_m, plant eq. 1 integrated by
//! RK4 with `substeps` steps per period, disturbances evaluated at every RK4 stage time.
//!
//! Each period k (t_k = k Ts): measure x(t_k), compute the control, hand the sample to the
//! recorder, integrate to t_{k+1}, check the state. A non-finite or exploding signal stops the
//! run and is reported as a [`Divergence`].
//!
//! The loop ([`advance`]) is written once, over the number type of a lane ([`Lane`]): one run
//! (`f64`; [`run`], [`run_with`] and [`advance_with`] are this case) or runs side by side (the
//! batch), each lane stopping on its own (`Data::live`). Its immutable half is a [`Model`], its
//! mutable half a [`Data`].

use crate::control::{ControlOutput, Controller, ControllerModel, ControllerState};
pub use crate::disturbance::Disturbances;
use crate::disturbance::SharedSines;
use crate::friction::{MotorFriction, NoFriction};
use crate::sensor::{Ideal, Sense};
use crate::error::{positive, ConfigError};
use crate::integrate::{rk4_step_inputs, stage_times, RightHandSide};
use crate::lane::Lane;
use crate::plant::{Dynamics, PlantParams, PlantRates, State, States};
#[cfg(feature = "std")]
pub use crate::trajectory::TrajectoryLog;

/// Loop settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Control period Ts [s].
    pub ts: f64,
    /// RK4 steps per control period (>= 1).
    pub substeps: usize,
    /// Number of control periods (T = steps Ts).
    pub steps: usize,
    /// Initial state x(0).
    pub x0: State,
    /// A state or torque beyond this magnitude counts as divergence.
    pub max_abs: f64,
}

impl SimConfig {
    pub fn validated(self) -> Result<Self, ConfigError> {
        positive("sim.Ts", self.ts)?;
        if self.substeps < 1 {
            return Err(ConfigError { field: "sim.substeps", value: self.substeps as f64, allowed: "integers >= 1" });
        }
        if self.steps < 1 {
            return Err(ConfigError { field: "sim.T", value: self.steps as f64 * self.ts, allowed: ">= Ts" });
        }
        for value in self.x0 {
            crate::error::finite("initial", value)?;
        }
        positive("sim.max_abs", self.max_abs)?;
        Ok(self)
    }
}

/// One control period as the recorder sees it (of one run, or of runs side by side).
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a, L: Lane = f64> {
    pub k: usize,
    pub t: f64,
    pub x: &'a States<L>,
    pub out: &'a ControlOutput<L>,
    /// The lanes still running (always true for one run: the loop stops with it).
    pub live: L::Mask,
}

/// Receives every control period (trajectory logs, online metrics, both).
pub trait Recorder<L: Lane = f64> {
    fn record(&mut self, sample: &Sample<L>);
}

impl<L: Lane, A: Recorder<L>, B: Recorder<L>> Recorder<L> for (A, B) {
    #[inline(always)]
    fn record(&mut self, sample: &Sample<L>) {
        self.0.record(sample);
        self.1.record(sample);
    }
}

/// Where and when a run stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// Time at which the bad value appeared [s].
    pub t: f64,
    /// Name of the signal: q, dq, th, dth or tau_m.
    pub signal: &'static str,
    pub value: f64,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOutcome {
    /// Control periods recorded.
    pub steps: usize,
    pub divergence: Option<Divergence>,
}

/// Where a run stands between two calls of [`advance_with`]: the periods recorded so far, the
/// plant state at the start of the next one, and the divergence that stopped it, if any. A run
/// advanced in pieces gives the same results, bit for bit, as one advanced in one go: time is
/// computed from the period index, and the controller, sensor and recorder keep their state
/// between the calls. This lets a caller look up between pieces (Ctrl-C, progress).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunProgress {
    /// Control periods recorded; the next period is this one.
    pub periods: usize,
    /// Plant state x(t_periods).
    pub x: State,
    pub divergence: Option<Divergence>,
}

impl RunProgress {
    /// A run that has not started: period 0, x(0) = `config.x0`.
    pub fn start(config: &SimConfig) -> Self {
        RunProgress { periods: 0, x: config.x0, divergence: None }
    }

    /// True once the run has diverged or recorded all `config.steps` periods.
    pub fn is_finished(&self, config: &SimConfig) -> bool {
        self.divergence.is_some() || self.periods >= config.steps
    }

    /// How the run ended (or stands, if it is not finished).
    pub fn outcome(&self) -> SimOutcome {
        SimOutcome { steps: self.periods, divergence: self.divergence }
    }
}

/// Runs the closed loop for `config.steps` periods (or until divergence), with an ideal sensor
/// and no motor friction.
pub fn run<R: Recorder>(
    plant: &PlantParams,
    controller: &mut Controller,
    config: &SimConfig,
    disturbances: &Disturbances,
    recorder: &mut R,
) -> SimOutcome {
    run_with(plant, controller, config, disturbances, &mut Ideal, &NoFriction, recorder)
}

/// [`run`] with a sensor model between plant and controller and motor friction added to tau_f
/// (T-eqs. 40-43).
pub fn run_with<S: Sense, F: MotorFriction, R: Recorder>(
    plant: &PlantParams,
    controller: &mut Controller,
    config: &SimConfig,
    disturbances: &Disturbances,
    sensor: &mut S,
    friction: &F,
    recorder: &mut R,
) -> SimOutcome {
    let mut progress = RunProgress::start(config);
    advance_with(plant, controller, config, disturbances, sensor, friction, recorder, &mut progress, config.steps);
    progress.outcome()
}

/// Runs the periods from `progress.periods` up to `until` (at most `config.steps`; sooner if
/// the run diverges) and moves `progress` on: [`advance`] for one run. Called again with the
/// same controller, sensor and recorder, it goes on where it stopped, with the results of one
/// uninterrupted [`run_with`].
#[allow(clippy::too_many_arguments)]
pub fn advance_with<S: Sense, F: MotorFriction, R: Recorder>(
    plant: &PlantParams,
    controller: &mut Controller,
    config: &SimConfig,
    disturbances: &Disturbances,
    sensor: &mut S,
    friction: &F,
    recorder: &mut R,
    progress: &mut RunProgress,
    until: usize,
) {
    if progress.divergence.is_some() {
        return;
    }
    let model = Model {
        plant: plant.rates(),
        controller: *controller.model(),
        disturbances: SharedSines::new(disturbances),
        ts: config.ts,
        substeps: config.substeps,
        max_abs: config.max_abs,
        joined: false,
    };
    let mut data = Data { x: progress.x, controller: controller.states(), periods: progress.periods, live: true };
    let mut divergence = None;
    advance(&model, &mut data, sensor, friction, recorder, until.min(config.steps), &mut |_, _, d| divergence = Some(d));
    controller.restore(&data.controller);
    *progress = RunProgress { periods: data.periods, x: data.x, divergence };
}

/// Names of the signals a divergence can name: the state, then the torque.
pub const SIGNAL_NAMES: [&str; 5] = ["q", "dq", "th", "dth", "tau_m"];

/// The immutable half of a closed loop (of one run, of runs side by side, or of the joints of
/// one chain side by side): plant, controller blocks, disturbances, time grid and bounds.
#[derive(Debug, Clone, Copy)]
pub struct Model<L: Lane = f64, P = PlantRates<L>> {
    pub plant: P,
    pub controller: ControllerModel<L>,
    pub disturbances: SharedSines<L>,
    /// Control period Ts [s].
    pub ts: f64,
    /// RK4 steps per control period.
    pub substeps: usize,
    /// A state or torque beyond this magnitude counts as divergence.
    pub max_abs: L,
    /// Whether the lanes are one system (the joints of a chain): the first lane out of bounds
    /// stops them all. Otherwise each lane stops on its own (runs side by side).
    pub joined: bool,
}

/// The mutable half of a closed loop: the plant state, the controller's block states, the
/// period reached and which lanes still run.
#[derive(Debug, Clone, Copy)]
pub struct Data<L: Lane = f64> {
    /// Plant state x(t_periods).
    pub x: States<L>,
    pub controller: ControllerState<L>,
    /// Control periods run; the next period is this one.
    pub periods: usize,
    /// Lanes that have not diverged.
    pub live: L::Mask,
}

impl<L: Lane> Data<L> {
    /// A loop at period 0 in state `x0`, every lane live.
    pub fn start(x0: States<L>) -> Self {
        Data { x: x0, controller: ControllerState::default(), periods: 0, live: L::mask_splat(true) }
    }
}

/// Runs the closed loop from `data.periods` up to period `until`, or until no lane is live;
/// `stopped(lane, steps, divergence)` hears of each lane that diverges, once. A period: measure
/// x(t_k), compute the control, check the torque, hand the sample to the recorder, integrate
/// to t_{k+1} with the torque held, check the state. Advanced in pieces it gives the results of
/// one uninterrupted call, bit for bit: time is computed from the period index, and the
/// controller, sensor and recorder keep their state between the calls.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn advance<L: Lane, P: Dynamics<L>, S: Sense<L>, F: MotorFriction<L>, R: Recorder<L>>(
    model: &Model<L, P>,
    data: &mut Data<L>,
    sensor: &mut S,
    friction: &F,
    recorder: &mut R,
    until: usize,
    stopped: &mut impl FnMut(usize, usize, Divergence),
) {
    // The common grid, one RK4 step per period, compiled as a loop of its own without the
    // substep loop (docs/performance.md).
    if model.substeps == 1 {
        periods::<L, P, S, F, R, true>(model, data, sensor, friction, recorder, until, stopped)
    } else {
        periods::<L, P, S, F, R, false>(model, data, sensor, friction, recorder, until, stopped)
    }
}

/// The loop of [`advance`]; `ONE_SUBSTEP` when `model.substeps == 1`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn periods<L: Lane, P: Dynamics<L>, S: Sense<L>, F: MotorFriction<L>, R: Recorder<L>, const ONE_SUBSTEP: bool>(
    model: &Model<L, P>,
    data: &mut Data<L>,
    sensor: &mut S,
    friction: &F,
    recorder: &mut R,
    until: usize,
    stopped: &mut impl FnMut(usize, usize, Divergence),
) {
    let substeps = if ONE_SUBSTEP { 1 } else { model.substeps };
    let h = model.ts / substeps as f64;
    let mut x = data.x;
    let mut k = data.periods;
    while k < until {
        let t = k as f64 * model.ts;
        let out = model.controller.step(&mut data.controller, t, &sensor.measure(&x));
        let bad_torque = !out.tau_m.abs().le(model.max_abs) & data.live;
        if L::any(bad_torque) {
            data.live = still_live(model, data.live, bad_torque);
            stop_lanes(bad_torque, k, t, &[out.tau_m], 4, model.max_abs, stopped);
            if !L::any(data.live) {
                break;
            }
        }
        recorder.record(&Sample { k, t, x: &x, out: &out, live: data.live });
        // j as f64 for substep j, counted in floating point (exact) to spare the conversion.
        let mut j = 0.0;
        for _ in 0..substeps {
            // Both disturbances once per distinct RK4 stage time (t_j, t_j + h/2, t_j + h), each
            // just before the first stage that needs it.
            let substep = Substep { model, friction, tau_m: out.tau_m, times: stage_times(t + j * h, h) };
            j += 1.0;
            x = rk4_step_inputs(&substep, &x, h);
        }
        k += 1;
        let inside = x.iter().fold(L::mask_splat(true), |all, v| all & v.abs().le(model.max_abs));
        let bad_state = !inside & data.live;
        if L::any(bad_state) {
            data.live = still_live(model, data.live, bad_state);
            stop_lanes(bad_state, k, k as f64 * model.ts, &x, 0, model.max_abs, stopped);
            if !L::any(data.live) {
                break;
            }
        }
    }
    data.x = x;
    data.periods = k;
}

/// The lanes live after `bad` left their bounds: all but those, or none where the lanes are
/// one system.
#[inline(always)]
fn still_live<L: Lane, P>(model: &Model<L, P>, live: L::Mask, bad: L::Mask) -> L::Mask {
    if model.joined {
        L::mask_splat(false)
    } else {
        live & !bad
    }
}

/// One RK4 substep of the plant (eq. 1) with the torque held: the disturbances at the stage
/// times (computed once per time), motor friction added to tau_f.
struct Substep<'a, L: Lane, P, F> {
    model: &'a Model<L, P>,
    friction: &'a F,
    tau_m: L,
    times: [f64; 3],
}

impl<L: Lane, P: Dynamics<L>, F: MotorFriction<L>> RightHandSide<L, 4> for Substep<'_, L, P, F> {
    /// (tau_f, tau_ext).
    type Input = [L; 2];
    #[inline(always)]
    fn input(&self, stage: usize) -> [L; 2] {
        self.model.disturbances.at(self.times[stage])
    }
    #[inline(always)]
    fn rates(&self, d: &[L; 2], x: &States<L>) -> States<L> {
        self.model.plant.derivative(x, self.tau_m, self.friction.added_to(d[0], x[3]), d[1])
    }
}

/// Tells `stopped` of every lane of `lanes`: the first of `values` (signals from
/// `first_signal` on, of [`SIGNAL_NAMES`]) out of bounds, at time `t`, after `steps` periods.
#[cold]
#[inline(never)]
fn stop_lanes<L: Lane>(
    lanes: L::Mask,
    steps: usize,
    t: f64,
    values: &[L],
    first_signal: usize,
    max_abs: L,
    stopped: &mut impl FnMut(usize, usize, Divergence),
) {
    for lane in (0..L::WIDTH).filter(|&i| L::mask_lane(lanes, i)) {
        let bound = max_abs.lane(lane);
        // NaN counts as out: |NaN| <= bound is false.
        let c = values.iter().position(|v| !(v.lane(lane).abs() <= bound)).unwrap_or(0);
        stopped(lane, steps, Divergence { t, signal: SIGNAL_NAMES[first_signal + c], value: values[c].lane(lane) });
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::control::ControllerConfig;
    use crate::plant::PlantParams;

    /// The paper's proposed controller and both disturbances, Ts = 1e-3 s, one substep.
    fn paper_model(steps: usize) -> (Model, SimConfig) {
        let controller = ControllerConfig::paper_proposed(1e-3);
        let sim = SimConfig { ts: 1e-3, substeps: 1, steps, x0: [0.0; 4], max_abs: 1e6 };
        let model = Model {
            plant: PlantParams::PAPER.rates(),
            controller: ControllerModel::new(&controller).unwrap(),
            disturbances: SharedSines::new(&Disturbances::paper_both()),
            ts: sim.ts,
            substeps: 1,
            max_abs: sim.max_abs,
            joined: false,
        };
        (model, sim)
    }

    #[test]
    fn the_one_substep_loop_is_the_general_loop_bit_for_bit() {
        let (model, sim) = paper_model(3000);
        let run = |one: bool| {
            let mut log = TrajectoryLog::new(sim.steps, 1);
            let mut data = Data::start(sim.x0);
            let mut never = |_: usize, _: usize, _: Divergence| panic!("the paper run does not diverge");
            if one {
                periods::<f64, _, _, _, _, true>(&model, &mut data, &mut Ideal, &NoFriction, &mut log, sim.steps, &mut never);
            } else {
                periods::<f64, _, _, _, _, false>(&model, &mut data, &mut Ideal, &NoFriction, &mut log, sim.steps, &mut never);
            }
            (data.x, data.periods, log)
        };
        let (x_one, k_one, one) = run(true);
        let (x_general, k_general, general) = run(false);
        assert_eq!((x_one, k_one), (x_general, k_general));
        assert_eq!(one.len(), sim.steps);
        for column in 0..TrajectoryLog::NAMES.len() {
            let bits = |log: &TrajectoryLog| log.column(column).iter().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>();
            assert_eq!(bits(&one), bits(&general), "column {}", TrajectoryLog::NAMES[column]);
        }
    }
}
