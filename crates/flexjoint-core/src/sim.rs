//! The sampled-data loop: controller at Ts, zero-order hold on tau_m, plant eq. 1 integrated by
//! RK4 with `substeps` steps per period, disturbances evaluated at every RK4 stage time.
//!
//! Each period k (t_k = k Ts): measure x(t_k), compute the control, hand the sample to the
//! recorder, integrate to t_{k+1}, check the state. A non-finite or exploding signal stops the
//! run and is reported as a [`Divergence`].

use crate::control::{ControlOutput, Controller};
use crate::friction::{MotorFriction, NoFriction};
use crate::sensor::{Ideal, Sense};
use crate::error::{positive, ConfigError};
use crate::integrate::{rk4_step_staged, stage_times};
use crate::plant::{PlantParams, State};
use crate::signal::Signal;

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

/// The disturbance torques of eq. 1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbances {
    /// Matched (motor-side) disturbance tau_f(t) [N m].
    pub tau_f: Signal,
    /// Mismatched (link-side) disturbance tau_ext(t) [N m].
    pub tau_ext: Signal,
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
    let h = config.ts / config.substeps as f64;
    let mut x = config.x0;
    // The disturbances depend on time only: they are evaluated ahead, AHEAD substeps at a time,
    // so that their sines run back to back instead of waiting on the state's chain. Same
    // values (same function, same arguments), same results.
    let mut ahead = Ahead::new(config, h);
    for k in 0..config.steps {
        let t = k as f64 * config.ts;
        let out = controller.step(t, &sensor.measure(&x));
        if !(out.tau_m.abs() <= config.max_abs) {
            return SimOutcome { steps: k, divergence: Some(Divergence { t, signal: "tau_m", value: out.tau_m }) };
        }
        recorder.record(&Sample { k, t, x: &x, out: &out });
        for _ in 0..config.substeps {
            // Each disturbance once per distinct RK4 stage time (t_j, t_j + h/2, t_j + h).
            let [tau_f, tau_ext] = ahead.next(disturbances);
            x = rk4_step_staged(|stage, xx| plant.derivative(xx, out.tau_m, tau_f[stage] + friction.torque(xx[3]), tau_ext[stage]), &x, h);
        }
        if let Some(i) = (0..4).find(|&i| !(x[i].abs() <= config.max_abs)) {
            let t_next = (k + 1) as f64 * config.ts;
            return SimOutcome { steps: k + 1, divergence: Some(Divergence { t: t_next, signal: STATE_NAMES[i], value: x[i] }) };
        }
    }
    SimOutcome { steps: config.steps, divergence: None }
}

/// Substeps whose disturbances are evaluated in one go.
const AHEAD: usize = 64;

/// tau_f and tau_ext at the three RK4 stage times of the coming substeps, computed as the loop
/// would: t = k Ts, t_j = t + j h, stage_times(t_j, h).
struct Ahead {
    values: [[[f64; 3]; 2]; AHEAD],
    next: usize,
    filled: usize,
    k: usize,
    j: usize,
    ts: f64,
    h: f64,
    substeps: usize,
}

impl Ahead {
    fn new(config: &SimConfig, h: f64) -> Self {
        Ahead { values: [[[0.0; 3]; 2]; AHEAD], next: 0, filled: 0, k: 0, j: 0, ts: config.ts, h, substeps: config.substeps }
    }

    #[inline(always)]
    fn next(&mut self, d: &Disturbances) -> [[f64; 3]; 2] {
        if self.next == self.filled {
            for slot in self.values.iter_mut() {
                let t = self.k as f64 * self.ts;
                let t_j = t + self.j as f64 * self.h;
                let times = stage_times(t_j, self.h);
                *slot = [times.map(|tt| d.tau_f.value(tt)), times.map(|tt| d.tau_ext.value(tt))];
                self.j += 1;
                if self.j == self.substeps {
                    self.j = 0;
                    self.k += 1;
                }
            }
            self.next = 0;
            self.filled = AHEAD;
        }
        self.next += 1;
        self.values[self.next - 1]
    }
}

/// Trajectory log kept in memory, every `decimate`-th period (std only). Capacity is reserved
/// up front, so recording never allocates.
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryLog {
    decimate: usize,
    /// Columns in the order of [`TrajectoryLog::NAMES`].
    pub columns: [Vec<f64>; 13],
}

#[cfg(feature = "std")]
impl TrajectoryLog {
    /// Column names: time, state, then the controller signals of [`ControlOutput`].
    pub const NAMES: [&'static str; 13] =
        ["t", "q", "dq", "th", "dth", "q_d", "th_d", "tau", "u0", "u_d", "tau_m", "sigma", "dhat"];

    pub fn new(steps: usize, decimate: usize) -> Self {
        let decimate = decimate.max(1);
        let rows = steps.div_ceil(decimate);
        TrajectoryLog { decimate, columns: core::array::from_fn(|_| Vec::with_capacity(rows)) }
    }
}

#[cfg(feature = "std")]
impl Recorder for TrajectoryLog {
    #[inline(always)]
    fn record(&mut self, s: &Sample) {
        if self.decimate != 1 && s.k % self.decimate != 0 {
            return;
        }
        let o = s.out;
        let row = [s.t, s.x[0], s.x[1], s.x[2], s.x[3], o.q_d, o.th_d, o.tau, o.u0, o.u_d, o.tau_m, o.sigma, o.dhat];
        for (column, value) in self.columns.iter_mut().zip(row) {
            column.push(value);
        }
    }
}
