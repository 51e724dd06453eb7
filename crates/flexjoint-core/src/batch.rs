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

use crate::control::Controller;
use crate::error::ConfigError;
use crate::friction::{Friction, NoFriction};
use crate::sensor::{Sense, Sensor};
use crate::integrate::stage_times;
use crate::metrics::{Metrics, MetricsSummary};
use crate::plant::PlantParams;
use crate::disturbance::SharedSines;
use crate::sim::{Divergence, Recorder, Sample, SimConfig};
pub use crate::run_spec::{RunSource, RunSpec};
pub use params::{overridden, Overrides, Param};
use plant_lanes::PlantLanes;

mod params;
mod plant_lanes;

/// Runs stepped together in one block. More runs side by side overlap more of their chains:
/// one thread took 68, 58, 55 and 53 ns per scenario-step with blocks of 8, 16, 32 and 64
/// (`flexjoint-bench 5 batch`).
pub const LANES: usize = 64;

/// How often (in control periods) a block looks at the cancel flag.
const CANCEL_CHECK: usize = 1024;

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

