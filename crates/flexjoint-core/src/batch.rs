//! Batches of independent runs: parameter sweeps, Monte Carlo studies, lists of scenarios.
//!
//! A batch is a [`RunSource`] (run `i` -> its [`RunSpec`]) and one [`RunRow`] of metrics per run.
//! Runs are built on demand from the source, so the memory a batch needs per run is its row and
//! whatever the source keeps (for overrides: one value per overridden parameter).
//!
//! Runs are stepped in lock-step blocks of up to [`LANES`] runs that share their time grid (Ts,
//! substeps, horizon) and the sine arguments of their disturbances (omega, phase and t0 of every
//! sine term; amplitudes, constants and steps may differ). Within a block each distinct sine is
//! evaluated once per RK4 stage time and shared by every run of the block (T-eq. 19). Every
//! run performs exactly the floating-point operations of [`crate::sim::run`] with a [`Metrics`]
//! recorder, in the same order, so a row is bit-identical to the single run's metrics, whatever
//! the block it landed in and whatever the number of threads (blocks are fixed by run index,
//! not by thread).
//!
//! With the `parallel` feature, [`run_batch`] spreads the blocks over a rayon thread pool.

extern crate alloc;

use alloc::vec::Vec;
use core::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::control::{Controller, ControllerConfig, MotorLaw, Switching};
use crate::error::ConfigError;
use crate::friction::{Friction, NoFriction};
use crate::sensor::{Sense, Sensor, SensorParams};
use crate::integrate::stage_times;
use crate::metrics::{Metrics, MetricsSummary};
use crate::plant::{PlantParams, Prefix};
use crate::signal::{Signal, Term, MAX_TERMS};
use crate::disturbance::SharedSines;
use crate::sim::{Disturbances, Divergence, Recorder, Sample, SimConfig};
use plant_lanes::PlantLanes;

mod plant_lanes;

/// Runs stepped together in one block. More runs side by side overlap more of their chains:
/// one thread took 68, 58, 55 and 53 ns per scenario-step with blocks of 8, 16, 32 and 64
/// (`flexjoint-bench 5 batch`).
pub const LANES: usize = 64;

/// How often (in control periods) a block looks at the cancel flag.
const CANCEL_CHECK: usize = 1024;

/// Everything one run needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSpec {
    /// The physical plant.
    pub plant: PlantParams,
    /// The controller (its `model` is the controller's nominal plant).
    pub controller: ControllerConfig,
    /// Time grid, initial state and divergence limit.
    pub sim: SimConfig,
    /// tau_f(t), tau_ext(t).
    pub disturbances: Disturbances,
    /// Start of the metrics window [s].
    pub window_start: f64,
    /// What the controller measures (T-eqs. 40-42); [`SensorParams::IDEAL`] for the paper's.
    pub sensor: SensorParams,
    /// Motor friction added to tau_f (T-eq. 43); None, or both coefficients 0, for none.
    pub friction: Option<Friction>,
}

impl RunSpec {
    /// Checks every part (the same checks the single run makes) and builds the controller.
    pub fn build(&self) -> Result<(PlantParams, Controller, SimConfig), ConfigError> {
        let plant = self.plant.validated(Prefix::Plant)?;
        let sim = self.sim.validated()?;
        crate::error::non_negative("sim.metrics_from", self.window_start)?;
        let controller = Controller::new(&self.controller)?;
        self.sensor_model()?;
        if let Some(f) = self.friction {
            Friction::new(f.viscous, f.coulomb, f.speed)?;
        }
        Ok((plant, controller, sim))
    }

    /// The sensor, or None when it is ideal (no noise, no quantisation, no delay).
    pub fn sensor_model(&self) -> Result<Option<Sensor>, ConfigError> {
        let p = &self.sensor;
        if p.noise_std == [0.0; 4] && p.counts_per_rev == 0 && p.delay == 0 {
            return Ok(None);
        }
        Sensor::new(*p).map(Some)
    }

    /// The friction, or None when both coefficients are 0.
    pub fn friction_model(&self) -> Option<Friction> {
        self.friction.filter(|f| f.viscous != 0.0 || f.coulomb != 0.0)
    }
}

/// Where batch runs come from: run `index` -> its spec. Must be deterministic.
pub trait RunSource: Sync {
    /// Number of runs.
    fn len(&self) -> usize;
    /// The spec of run `index` (0 <= index < len).
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError>;
    /// True when the batch has no runs.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl RunSource for [RunSpec] {
    fn len(&self) -> usize {
        <[RunSpec]>::len(self)
    }
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        Ok(self[index])
    }
}

impl RunSource for Vec<RunSpec> {
    fn len(&self) -> usize {
        self.as_slice().len()
    }
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        Ok(self[index])
    }
}

/// A scalar parameter of a [`RunSpec`] addressed by its scenario path (e.g. `plant.K`,
/// `controller.dob.cutoff`, `disturbance.tau_f[0].amplitude`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// `plant.{M, mgl, K, D, B}` (index 0..5 in that order).
    Plant(u8),
    /// `model.{M, mgl, K, D, B}`.
    Model(u8),
    /// `controller.B0`.
    B0,
    /// `controller.link.kp`.
    LinkKp,
    /// `controller.link.kd`.
    LinkKd,
    /// `controller.dob.order` (an integer).
    DobOrder,
    /// `controller.dob.cutoff`.
    DobCutoff,
    /// `controller.idapbc.{Kp_prime, Kd, Kf}` (law `paper`, index 0..3).
    PaperGain(u8),
    /// `controller.idapbc.{Kp, r4, r5}` (law `matched`, index 0..3).
    MatchedGain(u8),
    /// `controller.ismc.d_max`.
    DMax,
    /// `controller.ismc.phi`.
    Phi,
    /// `controller.ismc.{k1, k2}` (super-twisting, index 0..2).
    SuperTwisting(u8),
    /// `actuator.tau_max`.
    TauMax,
    /// `sensor.{noise_q, noise_dq, noise_th, noise_dth}`.
    SensorNoise(u8),
    /// `sensor.counts_per_rev` (an integer).
    SensorCounts,
    /// `sensor.delay` (an integer).
    SensorDelay,
    /// `sensor.seed` (an integer below 2^53, exact in f64).
    SensorSeed,
    /// `friction.{viscous, coulomb, speed}`.
    Friction(u8),
    /// `initial.{q, dq, th, dth}`.
    Initial(u8),
    /// `sim.max_abs`.
    MaxAbs,
    /// `sim.metrics_from`.
    MetricsFrom,
    /// A term of a signal: `which` 0 = reference.q_d, 1 = disturbance.tau_f,
    /// 2 = disturbance.tau_ext; `field` 0..5 = amplitude, omega, phase, t0, duration.
    Term { which: u8, term: u8, field: u8 },
}

const PLANT_KEYS: [&str; 5] = ["M", "mgl", "K", "D", "B"];
const PLANT_PATHS: [&str; 5] = ["plant.M", "plant.mgl", "plant.K", "plant.D", "plant.B"];
const MODEL_PATHS: [&str; 5] = ["model.M", "model.mgl", "model.K", "model.D", "model.B"];
const INITIAL_PATHS: [&str; 4] = ["initial.q", "initial.dq", "initial.th", "initial.dth"];
const SIGNAL_PATHS: [&str; 3] = ["reference.q_d", "disturbance.tau_f", "disturbance.tau_ext"];
const TERM_FIELDS: [&str; 5] = ["amplitude", "omega", "phase", "t0", "duration"];

impl Param {
    /// Parses a scenario path; `None` if it names no parameter that can vary within a batch
    /// (the time grid `sim.Ts`, `sim.T`, `sim.substeps` is shared by the runs of a batch).
    pub fn parse(path: &str) -> Option<Param> {
        let index = |keys: &[&str], key: &str| keys.iter().position(|k| *k == key).map(|i| i as u8);
        if let Some(key) = path.strip_prefix("plant.") {
            return index(&PLANT_KEYS, key).map(Param::Plant);
        }
        if let Some(key) = path.strip_prefix("model.") {
            return index(&PLANT_KEYS, key).map(Param::Model);
        }
        if let Some(key) = path.strip_prefix("initial.") {
            return index(&["q", "dq", "th", "dth"], key).map(Param::Initial);
        }
        if let Some(key) = path.strip_prefix("sensor.") {
            return match key {
                "counts_per_rev" => Some(Param::SensorCounts),
                "delay" => Some(Param::SensorDelay),
                "seed" => Some(Param::SensorSeed),
                _ => index(&["noise_q", "noise_dq", "noise_th", "noise_dth"], key).map(Param::SensorNoise),
            };
        }
        if let Some(key) = path.strip_prefix("friction.") {
            return index(&["viscous", "coulomb", "speed"], key).map(Param::Friction);
        }
        if let Some(key) = path.strip_prefix("controller.idapbc.") {
            return index(&["Kp_prime", "Kd", "Kf"], key)
                .map(Param::PaperGain)
                .or_else(|| index(&["Kp", "r4", "r5"], key).map(Param::MatchedGain));
        }
        match path {
            "controller.B0" => return Some(Param::B0),
            "controller.link.kp" => return Some(Param::LinkKp),
            "controller.link.kd" => return Some(Param::LinkKd),
            "controller.dob.order" => return Some(Param::DobOrder),
            "controller.dob.cutoff" => return Some(Param::DobCutoff),
            "controller.ismc.d_max" => return Some(Param::DMax),
            "controller.ismc.phi" => return Some(Param::Phi),
            "controller.ismc.k1" => return Some(Param::SuperTwisting(0)),
            "controller.ismc.k2" => return Some(Param::SuperTwisting(1)),
            "actuator.tau_max" => return Some(Param::TauMax),
            "sim.max_abs" => return Some(Param::MaxAbs),
            "sim.metrics_from" => return Some(Param::MetricsFrom),
            _ => {}
        }
        // reference.q_d[i].field, disturbance.tau_f[i].field, or without [i] for term 0.
        for (which, prefix) in SIGNAL_PATHS.iter().enumerate() {
            let Some(rest) = path.strip_prefix(prefix) else { continue };
            let (term, field) = if let Some(rest) = rest.strip_prefix('[') {
                let (number, field) = rest.split_once("].")?;
                (number.parse::<u8>().ok()?, field)
            } else {
                (0, rest.strip_prefix('.')?)
            };
            if term as usize >= MAX_TERMS {
                return None;
            }
            let field = index(&TERM_FIELDS, field)?;
            return Some(Param::Term { which: which as u8, term, field });
        }
        None
    }

    /// The scenario path of this parameter (term paths with their index).
    pub fn path(&self) -> &'static str {
        match *self {
            Param::Plant(i) => PLANT_PATHS[i as usize],
            Param::Model(i) => MODEL_PATHS[i as usize],
            Param::B0 => "controller.B0",
            Param::LinkKp => "controller.link.kp",
            Param::LinkKd => "controller.link.kd",
            Param::DobOrder => "controller.dob.order",
            Param::DobCutoff => "controller.dob.cutoff",
            Param::PaperGain(i) => ["controller.idapbc.Kp_prime", "controller.idapbc.Kd", "controller.idapbc.Kf"][i as usize],
            Param::MatchedGain(i) => ["controller.idapbc.Kp", "controller.idapbc.r4", "controller.idapbc.r5"][i as usize],
            Param::DMax => "controller.ismc.d_max",
            Param::Phi => "controller.ismc.phi",
            Param::SuperTwisting(i) => ["controller.ismc.k1", "controller.ismc.k2"][i as usize],
            Param::TauMax => "actuator.tau_max",
            Param::SensorNoise(i) => ["sensor.noise_q", "sensor.noise_dq", "sensor.noise_th", "sensor.noise_dth"][i as usize],
            Param::SensorCounts => "sensor.counts_per_rev",
            Param::SensorDelay => "sensor.delay",
            Param::SensorSeed => "sensor.seed",
            Param::Friction(i) => ["friction.viscous", "friction.coulomb", "friction.speed"][i as usize],
            Param::Initial(i) => INITIAL_PATHS[i as usize],
            Param::MaxAbs => "sim.max_abs",
            Param::MetricsFrom => "sim.metrics_from",
            Param::Term { which, .. } => SIGNAL_PATHS[which as usize],
        }
    }

    /// Sets this parameter of `spec` to `value`. Errors when the parameter does not exist in
    /// this composition (DOB or ISMC off, gain of the other motor law, missing signal term) or
    /// the value is not representable (a non-integral DOB order); ranges are checked when the
    /// run is built ([`RunSpec::build`]).
    pub fn set(&self, spec: &mut RunSpec, value: f64) -> Result<(), ConfigError> {
        fn plant_field(p: &mut PlantParams, i: u8) -> &mut f64 {
            match i {
                0 => &mut p.m,
                1 => &mut p.mgl,
                2 => &mut p.k,
                3 => &mut p.d,
                _ => &mut p.b,
            }
        }
        let c = &mut spec.controller;
        match *self {
            Param::Plant(i) => *plant_field(&mut spec.plant, i) = value,
            Param::Model(i) => *plant_field(&mut c.model, i) = value,
            Param::B0 => c.b0 = value,
            Param::LinkKp => c.link.kp = value,
            Param::LinkKd => c.link.kd = value,
            Param::DobOrder | Param::DobCutoff => {
                let Some(dob) = c.dob.as_mut() else {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.dob.enabled is false" });
                };
                if *self == Param::DobCutoff {
                    dob.cutoff = value;
                } else if value.fract() == 0.0 && (1.0..=6.0).contains(&value) {
                    dob.order = value as usize;
                } else {
                    return Err(ConfigError { field: self.path(), value, allowed: "integers 1 ..= 6" });
                }
            }
            Param::PaperGain(i) => match &mut c.motor {
                MotorLaw::Paper { kp_prime, kd, kf } => *[kp_prime, kd, kf][i as usize] = value,
                MotorLaw::Matched { .. } => {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: not a gain of law 'matched'" })
                }
            },
            Param::MatchedGain(i) => match &mut c.motor {
                MotorLaw::Matched { kp, r4, r5 } => *[kp, r4, r5][i as usize] = value,
                MotorLaw::Paper { .. } => {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: not a gain of law 'paper'" })
                }
            },
            Param::SuperTwisting(i) => match c.ismc.as_mut().map(|m| &mut m.switching) {
                Some(Switching::SuperTwisting { k1, k2 }) => *[k1, k2][i as usize] = value,
                _ => {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.ismc.switching is not 'super_twisting'" })
                }
            },
            Param::TauMax => c.tau_max = Some(value),
            Param::SensorNoise(i) => spec.sensor.noise_std[i as usize] = value,
            Param::SensorCounts | Param::SensorDelay | Param::SensorSeed => {
                let limit = match self {
                    Param::SensorCounts => (1u64 << 31) as f64,
                    Param::SensorDelay => crate::sensor::MAX_DELAY as f64,
                    _ => ((1u64 << 53) - 1) as f64,
                };
                if !(value.fract() == 0.0 && (0.0..=limit).contains(&value)) {
                    return Err(ConfigError { field: self.path(), value, allowed: "integers in range (seeds below 2^53 in a batch)" });
                }
                match self {
                    Param::SensorCounts => spec.sensor.counts_per_rev = value as u32,
                    Param::SensorDelay => spec.sensor.delay = value as usize,
                    _ => spec.sensor.seed = value as u64,
                }
            }
            Param::Friction(i) => {
                let f = spec.friction.get_or_insert(Friction { viscous: 0.0, coulomb: 0.0, speed: 0.01 });
                *[&mut f.viscous, &mut f.coulomb, &mut f.speed][i as usize] = value;
            }
            Param::DMax | Param::Phi => {
                let Some(ismc) = c.ismc.as_mut() else {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.ismc.enabled is false" });
                };
                if *self == Param::DMax {
                    ismc.d_max = value;
                } else if let Switching::Sat { phi } = &mut ismc.switching {
                    *phi = value;
                } else {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.ismc.switching is 'sign'" });
                }
            }
            Param::Initial(i) => spec.sim.x0[i as usize] = value,
            Param::MaxAbs => spec.sim.max_abs = value,
            Param::MetricsFrom => spec.window_start = value,
            Param::Term { which, term, field } => {
                let signal = match which {
                    0 => &mut c.reference,
                    1 => &mut spec.disturbances.tau_f,
                    _ => &mut spec.disturbances.tau_ext,
                };
                let mut terms: [Term; MAX_TERMS] = [Term::ZERO; MAX_TERMS];
                let n = signal.terms().len();
                if term as usize >= n {
                    return Err(ConfigError { field: self.path(), value: term as f64, allowed: "indices of existing terms" });
                }
                terms[..n].copy_from_slice(signal.terms());
                let t = &mut terms[term as usize];
                *[&mut t.amplitude, &mut t.omega, &mut t.phase, &mut t.t0, &mut t.duration][field as usize] = value;
                *signal = Signal::new(SIGNAL_PATHS[which as usize], &terms[..n])?;
            }
        }
        Ok(())
    }
}

/// A base spec with some parameters overridden per run: `columns[j][i]` is the value of
/// `params[j]` in run `i`.
#[derive(Debug, Clone)]
pub struct Overrides<'a> {
    pub base: RunSpec,
    pub params: &'a [Param],
    pub columns: &'a [&'a [f64]],
}

impl RunSource for Overrides<'_> {
    fn len(&self) -> usize {
        self.columns.first().map_or(1, |c| c.len())
    }
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        let mut spec = self.base;
        for (param, column) in self.params.iter().zip(self.columns) {
            param.set(&mut spec, column[index])?;
        }
        Ok(spec)
    }
}

/// The result of one run of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunRow {
    /// The metrics, as [`Metrics::summary`] gives them for the single run.
    pub metrics: MetricsSummary,
    /// Control periods run.
    pub steps: usize,
    /// Where and why the run stopped early, if it did.
    pub divergence: Option<Divergence>,
    /// False if the batch was cancelled before this run finished (the row is then empty).
    pub completed: bool,
}

/// Shared progress and cancellation of a running batch.
#[derive(Debug, Default)]
pub struct Control {
    /// Runs finished so far.
    pub done: AtomicUsize,
    /// Set to stop the batch: runs not finished are left with `completed = false`.
    pub cancel: AtomicBool,
}

/// The error of a batch: which run and what was wrong with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchError {
    pub run: usize,
    pub error: ConfigError,
}

/// Checks every run of `source` (building each controller once); returns the bad run of lowest
/// index (with `parallel`, on the global rayon pool). The runs themselves are built again when they run.
pub fn validate(source: &(impl RunSource + ?Sized)) -> Result<(), BatchError> {
    let check = |run: usize| source.spec(run).and_then(|s| s.build()).err().map(|error| BatchError { run, error });
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        // The first bad run by index, whatever the thread that finds it.
        match (0..source.len()).into_par_iter().find_map_first(check) {
            Some(error) => Err(error),
            None => Ok(()),
        }
    }
    #[cfg(not(feature = "parallel"))]
    match (0..source.len()).find_map(check) {
        Some(error) => Err(error),
        None => Ok(()),
    }
}

/// Runs every run of `source` into `rows` (`rows.len() == source.len()`), on the current
/// thread (or, with the `parallel` feature, on the rayon pool the call is made in).
/// Call [`validate`] first: a run whose spec fails to build here is left not completed.
pub fn run_batch(source: &(impl RunSource + ?Sized), rows: &mut [RunRow], control: &Control) {
    assert_eq!(rows.len(), source.len(), "one row per run");
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        rows.par_chunks_mut(LANES)
            .enumerate()
            .for_each(|(block, chunk)| run_block(source, block * LANES, chunk, control));
    }
    #[cfg(not(feature = "parallel"))]
    for (block, chunk) in rows.chunks_mut(LANES).enumerate() {
        run_block(source, block * LANES, chunk, control);
    }
}

/// [`run_batch`] on a rayon pool of `threads` threads (0: one per core). The rows do not depend
/// on `threads`.
#[cfg(feature = "parallel")]
pub fn run_batch_threads(
    source: &(impl RunSource + ?Sized),
    rows: &mut [RunRow],
    control: &Control,
    threads: usize,
) -> Result<(), rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    pool.install(|| run_batch(source, rows, control));
    Ok(())
}

/// One run of a block: its parameters, controller, state and accumulators.
struct Lane {
    plant: PlantParams,
    controller: Controller,
    sim: SimConfig,
    disturbances: SharedSines,
    sensor: Option<alloc::boxed::Box<Sensor>>,
    friction: Option<Friction>,
    metrics: Metrics,
    row: usize,
    alive: bool,
    /// Where the run stopped early and after how many periods.
    stopped: Option<(Divergence, usize)>,
}

/// What the runs of one lock-step group must share: the time grid and the sine arguments of
/// their disturbances (the sines are evaluated once for the group).
fn same_shape(a: &Lane, b: &Lane) -> bool {
    a.sim.ts.to_bits() == b.sim.ts.to_bits()
        && a.sim.substeps == b.sim.substeps
        && a.sim.steps == b.sim.steps
        && a.disturbances.same_sines(&b.disturbances)
}

fn run_block(source: &(impl RunSource + ?Sized), first: usize, rows: &mut [RunRow], control: &Control) {
    if control.cancel.load(Ordering::Relaxed) {
        return;
    }
    let mut lanes: Vec<Lane> = Vec::with_capacity(rows.len());
    for (offset, row) in rows.iter_mut().enumerate() {
        *row = RunRow::default();
        let Ok(spec) = source.spec(first + offset) else { continue };
        let Ok((plant, controller, sim)) = spec.build() else { continue };
        let Ok(sensor) = spec.sensor_model() else { continue };
        lanes.push(Lane {
            plant,
            controller,
            sim,
            disturbances: SharedSines::new(&spec.disturbances),
            sensor: sensor.map(alloc::boxed::Box::new),
            friction: spec.friction_model(),
            metrics: Metrics::new(spec.window_start, sim.ts),
            row: offset,
            alive: true,
            stopped: None,
        });
    }
    // Consecutive runs of the same shape step together.
    let mut start = 0;
    while start < lanes.len() {
        let mut end = start + 1;
        while end < lanes.len() && same_shape(&lanes[start], &lanes[end]) {
            end += 1;
        }
        let group = &mut lanes[start..end];
        if run_group(group, control) {
            for lane in group.iter() {
                let row = &mut rows[lane.row];
                row.metrics = lane.metrics.summary();
                row.completed = true;
                match lane.stopped {
                    None => row.steps = lane.sim.steps,
                    Some((divergence, steps)) => {
                        row.steps = steps;
                        row.divergence = Some(divergence);
                    }
                }
            }
            control.done.fetch_add(group.len(), Ordering::Relaxed);
        }
        start = end;
    }
}

const SIGNAL_NAMES: [&str; 5] = ["q", "dq", "th", "dth", "tau_m"];

fn stop(lane: &mut Lane, t: f64, signal: usize, value: f64, steps: usize) {
    lane.alive = false;
    lane.stopped = Some((Divergence { t, signal: SIGNAL_NAMES[signal], value }, steps));
}

/// Runs a group of lanes of one shape to the end; false if cancelled.
///
/// Per period: each lane's controller and recorder; then the RK4 substeps of all lanes side by
/// side ([`PlantLanes`]), so that the independent chains of different runs (sine, divisions)
/// overlap in the processor. Each lane performs exactly the operations of `sim::run_with`, in
/// the same order.
// Inlined into its block, wherever it is compiled: the Python extension module measured 64 ->
// 62 ns per scenario-step on one thread.
#[inline(always)]
fn run_group(lanes: &mut [Lane], control: &Control) -> bool {
    let sim = lanes[0].sim;
    let (ts, substeps, steps) = (sim.ts, sim.substeps, sim.steps);
    let h = ts / substeps as f64;
    let (mut live, mut plant) = gather(lanes, &[], None);
    // Disturbances of every lane at the three stage times of a substep.
    let (mut tau_f, mut tau_ext) = ([[0.0; LANES]; 3], [[0.0; LANES]; 3]);
    for k in 0..steps {
        if k % CANCEL_CHECK == 0 && k > 0 && control.cancel.load(Ordering::Relaxed) {
            return false;
        }
        let t = k as f64 * ts;
        // Controller and recorder (sim::run_with, first half of a period).
        let mut stopped = false;
        for (a, &i) in live.iter().enumerate() {
            let lane = &mut lanes[i];
            let x = plant.state(a);
            // The ideal sensor is the identity.
            let y = match &mut lane.sensor {
                None => x,
                Some(sensor) => sensor.measure(&x),
            };
            let out = lane.controller.step(t, &y);
            if !(out.tau_m.abs() <= lane.sim.max_abs) {
                stop(lane, t, 4, out.tau_m, k);
                stopped = true;
                continue;
            }
            lane.metrics.record(&Sample { k, t, x: &x, out: &out });
            plant.tau_m[a] = out.tau_m;
        }
        if stopped {
            (live, plant) = gather(lanes, &live, Some(&plant));
            if live.is_empty() {
                break;
            }
        }
        // Plant: RK4 substeps, the sines of the disturbances shared by the group.
        let mut j = 0.0;
        for _ in 0..substeps {
            let times = stage_times(t + j * h, h);
            j += 1.0;
            let sines = times.map(|stage_t| lanes[live[0]].disturbances.sines(stage_t));
            for (a, &i) in live.iter().enumerate() {
                for s in 0..3 {
                    [tau_f[s][a], tau_ext[s][a]] = lanes[i].disturbances.values(&sines[s], times[s]);
                }
            }
            plant.rk4_step(h, &tau_f, &tau_ext);
        }
        for (a, &i) in live.iter().enumerate() {
            let x = plant.state(a);
            let lane = &mut lanes[i];
            if let Some(c) = x.iter().position(|v| !(v.abs() <= lane.sim.max_abs)) {
                stop(lane, (k + 1) as f64 * ts, c, x[c], k + 1);
                stopped = true;
            }
        }
        if stopped {
            (live, plant) = gather(lanes, &live, Some(&plant));
            if live.is_empty() {
                break;
            }
        }
    }
    true
}

/// The lanes still alive, in order, and their plants side by side: from the initial states, or
/// from `previous` (whose lane a is `lanes[previous_live[a]]`: state and held torque) once
/// some have stopped.
fn gather(lanes: &[Lane], previous_live: &[usize], previous: Option<&PlantLanes>) -> (Vec<usize>, PlantLanes) {
    let live: Vec<usize> = (0..lanes.len()).filter(|&i| lanes[i].alive).collect();
    let plants: Vec<(PlantParams, Option<Friction>)> = live.iter().map(|&i| (lanes[i].plant, lanes[i].friction)).collect();
    let mut plant = PlantLanes::new(&plants);
    for (a, &i) in live.iter().enumerate() {
        match previous {
            None => plant.set_state(a, &lanes[i].sim.x0),
            Some(previous) => {
                let before = previous_live.iter().position(|&p| p == i).expect("a live lane was live before");
                plant.set_state(a, &previous.state(before));
                plant.tau_m[a] = previous.tau_m[before];
            }
        }
    }
    (live, plant)
}

/// Runs one spec alone with any recorder (for the trajectories of chosen runs): the single-run
/// engine, so its metrics equal the batch row.
pub fn run_one<R: Recorder>(spec: &RunSpec, recorder: &mut R) -> Result<crate::sim::SimOutcome, ConfigError> {
    use crate::sim::run_with;
    let (plant, mut controller, sim) = spec.build()?;
    let d = &spec.disturbances;
    Ok(match (spec.sensor_model()?, spec.friction_model()) {
        (None, None) => crate::sim::run(&plant, &mut controller, &sim, d, recorder),
        (None, Some(f)) => run_with(&plant, &mut controller, &sim, d, &mut crate::sensor::Ideal, &f, recorder),
        (Some(mut s), None) => run_with(&plant, &mut controller, &sim, d, &mut s, &NoFriction, recorder),
        (Some(mut s), Some(f)) => run_with(&plant, &mut controller, &sim, d, &mut s, &f, recorder),
    })
}
