//! The sampled-data loop: controller at Ts, zero-order hold on tau_m, plant eq. 1 integrated by
//! RK4 with `substeps` steps per period, disturbances evaluated at every RK4 stage time.
//!
//! Each period k (t_k = k Ts): measure x(t_k), compute the control, hand the sample to the
//! recorder, integrate to t_{k+1}, check the state. A non-finite or exploding signal stops the
//! run and is reported as a [`Divergence`].

use crate::control::{ControlOutput, Controller};
pub use crate::disturbance::Disturbances;
use crate::disturbance::SharedSines;
use crate::friction::{MotorFriction, NoFriction};
use crate::sensor::{Ideal, Sense};
use crate::error::{positive, ConfigError};
use crate::integrate::{rk4_step_inputs, stage_times};
use crate::plant::{PlantParams, PlantRates, State};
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

/// One control period as the recorder sees it.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    pub k: usize,
    pub t: f64,
    pub x: &'a State,
    pub out: &'a ControlOutput,
}

/// Receives every control period (trajectory logs, online metrics, both).
pub trait Recorder {
    fn record(&mut self, sample: &Sample);
}

impl<A: Recorder, B: Recorder> Recorder for (A, B) {
    #[inline(always)]
    fn record(&mut self, sample: &Sample) {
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

const STATE_NAMES: [&str; 4] = ["q", "dq", "th", "dth"];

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
/// the run diverges) and moves `progress` on. Called again with the same controller, sensor
/// and recorder, it goes on where it stopped, with the results of one uninterrupted [`run_with`].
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
    // The loop runs to the `steps` of a copy of the config that ends at `until`, and hands its
    // progress back by value. Against the loop over a whole run before it could stop (callgrind,
    // the bench's loops): 516 instructions per period instead of 515 with metrics only, 562
    // instead of 559 with the log (register moves and a reload of the bound), the same speed in
    // interleaved runs. `until` as one more argument with the progress written through a
    // pointer made 518 and 562; inlining this function into its callers 505 and 553, but the
    // loop then ran 2 % slower.
    let piece = SimConfig { steps: until.min(config.steps), ..*config };
    let disturbances = SharedSines::new(disturbances);
    let plant = plant.rates();
    // The common grid, one RK4 step per period, compiled as a loop of its own without the
    // substep loop: 75.6 -> 74.0 ns per period (`make bench`, metrics only).
    *progress = if config.substeps == 1 {
        periods::<_, _, _, true>(&plant, controller, &piece, &disturbances, sensor, friction, recorder, *progress)
    } else {
        periods::<_, _, _, false>(&plant, controller, &piece, &disturbances, sensor, friction, recorder, *progress)
    };
}

/// The loop of [`advance_with`], periods `from.periods..config.steps`; `ONE_SUBSTEP` when
/// `config.substeps == 1`. Returns where the run stands after them.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn periods<S: Sense, F: MotorFriction, R: Recorder, const ONE_SUBSTEP: bool>(
    plant: &PlantRates,
    controller: &mut Controller,
    config: &SimConfig,
    disturbances: &SharedSines,
    sensor: &mut S,
    friction: &F,
    recorder: &mut R,
    from: RunProgress,
) -> RunProgress {
    let substeps = if ONE_SUBSTEP { 1 } else { config.substeps };
    let h = config.ts / substeps as f64;
    let mut x = from.x;
    // One exit from the loop (break, then return): with a return in each check the loop ran
    // 6 ns per period slower (`make bench`).
    let mut outcome = SimOutcome { steps: config.steps, divergence: None };
    for k in from.periods..config.steps {
        let t = k as f64 * config.ts;
        let out = controller.step(t, &sensor.measure(&x));
        if !(out.tau_m.abs() <= config.max_abs) {
            outcome = SimOutcome { steps: k, divergence: Some(Divergence { t, signal: "tau_m", value: out.tau_m }) };
            break;
        }
        recorder.record(&Sample { k, t, x: &x, out: &out });
        // j as f64 for substep j, counted in floating point (exact) to spare the conversion.
        let mut j = 0.0;
        for _ in 0..substeps {
            // Both disturbances once per distinct RK4 stage time (t_j, t_j + h/2, t_j + h), each
            // just before the first stage that needs it.
            let times = stage_times(t + j * h, h);
            j += 1.0;
            x = rk4_step_inputs(
                |stage| disturbances.at(times[stage]),
                |d, xx| plant.derivative(xx, out.tau_m, friction.added_to(d[0], xx[3]), d[1]),
                &x,
                h,
            );
        }
        if !x.iter().all(|v| v.abs() <= config.max_abs) {
            outcome = state_diverged(&x, k + 1, config);
            break;
        }
    }
    RunProgress { periods: outcome.steps, x, divergence: outcome.divergence }
}

/// The outcome of a run whose state left the bounds after `steps` periods: the first signal out.
#[cold]
fn state_diverged(x: &State, steps: usize, config: &SimConfig) -> SimOutcome {
    let i = x.iter().position(|v| !(v.abs() <= config.max_abs)).unwrap_or(0);
    let t = steps as f64 * config.ts;
    SimOutcome { steps, divergence: Some(Divergence { t, signal: STATE_NAMES[i], value: x[i] }) }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::control::ControllerConfig;

    /// The paper's proposed controller and both disturbances, Ts = 1e-3 s, one substep.
    fn paper_loop(steps: usize) -> (ControllerConfig, SimConfig, Disturbances) {
        let controller = ControllerConfig::paper_proposed(1e-3);
        let sim = SimConfig { ts: 1e-3, substeps: 1, steps, x0: [0.0; 4], max_abs: 1e6 };
        (controller, sim, Disturbances::paper_both())
    }

    #[test]
    fn the_one_substep_loop_is_the_general_loop_bit_for_bit() {
        let (controller, sim, disturbances) = paper_loop(3000);
        let shared = SharedSines::new(&disturbances);
        let rates = PlantParams::PAPER.rates();
        let mut general = TrajectoryLog::new(sim.steps, 1);
        let mut c = Controller::new(&controller).unwrap();
        let general_progress = periods::<_, _, _, false>(&rates, &mut c, &sim, &shared, &mut Ideal, &NoFriction, &mut general, RunProgress::start(&sim));
        let mut one = TrajectoryLog::new(sim.steps, 1);
        let mut c = Controller::new(&controller).unwrap();
        let one_progress = periods::<_, _, _, true>(&rates, &mut c, &sim, &shared, &mut Ideal, &NoFriction, &mut one, RunProgress::start(&sim));
        assert_eq!(one_progress, general_progress);
        assert_eq!(one.len(), sim.steps);
        for column in 0..TrajectoryLog::NAMES.len() {
            let bits = |log: &TrajectoryLog| log.column(column).iter().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>();
            assert_eq!(bits(&one), bits(&general), "column {}", TrajectoryLog::NAMES[column]);
        }
    }
}
