//! Batches of independent runs: parameter sweeps, Monte Carlo studies, lists of scenarios.
//!
//! A batch is a [`RunSource`] (run `i` -> its [`RunSpec`]) and one [`RunRow`] of metrics per run.
//! Runs are built on demand from the source, so the memory a batch needs per run is its row and
//! whatever the source keeps (for overrides: one value per overridden parameter).
//!
//! Runs are taken in blocks of [`LANES`] consecutive runs; within a block, runs of one
//! composition (the same blocks and kinds of terms, the same time grid; any parameter values)
//! step side by side through the one closed loop of [`crate::sim::advance`], as the lanes of
//! vector registers (16 runs with AVX-512F, 8 with AVX2, 4 as plain arrays elsewhere; at most
//! [`MAX_WIDTH`]). Each lane computes exactly what the single run computes, since the loop is
//! the same code and a lane's operations are the scalar ones, so a row equals the single run's
//! metrics bit for bit by construction, whatever the block and the number of threads. A run
//! that diverges stops being recorded (its lane is masked) while the others go on.
//!
//! With the `parallel` feature, [`run_batch`] spreads the blocks over a rayon thread pool.

extern crate alloc;

use alloc::vec::Vec;
use core::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::control::{ControllerModel, ControllerShape};
use crate::disturbance::{SharedSines, SinesShape};
use crate::error::ConfigError;
use crate::friction::{Friction, MotorFriction, NoFriction};
use crate::lane::{isa_dispatch, Isa, Lane, Wide};
use crate::metrics::{Metrics, MetricsSummary};
use crate::plant::{PlantParams, States};
use crate::sensor::{Sense, Sensor};
use crate::sim::{advance, Data, Divergence, Model, Recorder, SimConfig};
pub use crate::run_spec::{RunSource, RunSpec};
pub use params::{overridden, Overrides, Param};

mod params;

/// Runs handed to one thread at a time (a block, fixed by run index, so the rows do not depend
/// on the threads); within a block, runs of one composition step side by side ([`MAX_WIDTH`] at most).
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
    let isa = Isa::detect();
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        rows.par_chunks_mut(LANES)
            .enumerate()
            .for_each(|(block, chunk)| run_block(source, block * LANES, chunk, control, isa));
    }
    #[cfg(not(feature = "parallel"))]
    for (block, chunk) in rows.chunks_mut(LANES).enumerate() {
        run_block(source, block * LANES, chunk, control, isa);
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

/// The most runs one kernel steps side by side (sixteen, in two AVX-512 registers).
pub const MAX_WIDTH: usize = 16;

// The lanes of each instruction set's kernel: a pair of registers (AVX-512F, AVX2) or four
// plain lanes.
#[cfg(target_arch = "x86_64")]
type Avx512Lanes = crate::lane::Pair<crate::lane::x86::F64x8>;
#[cfg(target_arch = "x86_64")]
type Avx2Lanes = crate::lane::Pair<crate::lane::x86::F64x4>;
type PortableLanes = Wide<4>;

#[cfg(target_arch = "x86_64")]
const _: () = assert!(Avx512Lanes::WIDTH <= MAX_WIDTH && Avx2Lanes::WIDTH <= MAX_WIDTH);
const _: () = assert!(PortableLanes::WIDTH <= MAX_WIDTH);

/// Runs side by side in one kernel of `isa`.
fn width(isa: Isa) -> usize {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => Avx512Lanes::WIDTH,
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => Avx2Lanes::WIDTH,
        _ => PortableLanes::WIDTH,
    }
}

isa_dispatch! {
    /// [`run_lanes`] on the lanes of `isa`, as many as [`width`] gives.
    fn run_lanes_on(runs: &[&Built], control: &Control) -> Option<Vec<RunRow>>;
    compiled;
    avx512 => run_lanes::<Avx512Lanes>(runs, control);
    avx2 => run_lanes::<Avx2Lanes>(runs, control);
    portable => run_lanes::<PortableLanes>(runs, control);
}

/// What must agree for runs to step side by side (their parameters may differ): the blocks of
/// the controller and their kinds, the kinds of the disturbances' terms, the time grid, and
/// whether there is a sensor model or friction.
#[derive(Debug, Clone, PartialEq)]
struct Composition {
    controller: ControllerShape,
    sines: SinesShape,
    ts: u64,
    substeps: usize,
    steps: usize,
    sensor: bool,
    friction: bool,
}

/// One run of a block, built: its scalar model, sensor and friction.
struct Built {
    row: usize,
    plant: PlantParams,
    controller: ControllerModel,
    sim: SimConfig,
    disturbances: SharedSines,
    window_start: f64,
    sensor: Option<Sensor>,
    friction: Option<Friction>,
}

impl Built {
    fn composition(&self) -> Composition {
        Composition {
            controller: self.controller.shape(),
            sines: self.disturbances.shape(),
            ts: self.sim.ts.to_bits(),
            substeps: self.sim.substeps,
            steps: self.sim.steps,
            sensor: self.sensor.is_some(),
            friction: self.friction.is_some(),
        }
    }
}

fn run_block(source: &(impl RunSource + ?Sized), first: usize, rows: &mut [RunRow], control: &Control, isa: Isa) {
    if control.cancel.load(Ordering::Relaxed) {
        return;
    }
    let mut built: Vec<Built> = Vec::with_capacity(rows.len());
    for (offset, row) in rows.iter_mut().enumerate() {
        *row = RunRow::default();
        let Ok(spec) = source.spec(first + offset) else { continue };
        let Ok((plant, controller, sim)) = spec.build() else { continue };
        let Ok(sensor) = spec.sensor_model() else { continue };
        built.push(Built {
            row: offset,
            plant,
            controller: *controller.model(),
            sim,
            disturbances: SharedSines::new(&spec.disturbances),
            window_start: spec.window_start,
            sensor,
            friction: spec.friction_model(),
        });
    }
    // Runs of one composition, in order of index, step side by side.
    let mut groups: Vec<(Composition, Vec<usize>)> = Vec::new();
    for (i, run) in built.iter().enumerate() {
        let composition = run.composition();
        match groups.iter_mut().find(|(c, _)| *c == composition) {
            Some((_, members)) => members.push(i),
            None => groups.push((composition, alloc::vec![i])),
        }
    }
    for (_, members) in &groups {
        for chunk in members.chunks(width(isa)) {
            let lanes: Vec<&Built> = chunk.iter().map(|&i| &built[i]).collect();
            let Some(results) = run_lanes_on(isa, &lanes, control) else { return };
            for (run, result) in lanes.iter().zip(results) {
                rows[run.row] = result;
            }
            control.done.fetch_add(chunk.len(), Ordering::Relaxed);
        }
    }
}

/// Runs up to `L::WIDTH` runs of one composition side by side; the lanes beyond them repeat
/// the first run and are not live. None if the batch was cancelled.
#[inline(always)]
fn run_lanes<L: Lane>(runs: &[&Built], control: &Control) -> Option<Vec<RunRow>> {
    let lane = |i: usize| runs[i.min(runs.len() - 1)];
    let first = runs[0];
    let model = Model::<L> {
        plant: PlantParams::stack(|i| &lane(i).plant).rates(),
        controller: ControllerModel::stack(|i| &lane(i).controller),
        disturbances: SharedSines::stack(|i| &lane(i).disturbances),
        ts: first.sim.ts,
        substeps: first.sim.substeps,
        max_abs: L::from_fn(|i| lane(i).sim.max_abs),
        joined: false,
    };
    let mut data = Data::start(core::array::from_fn(|c| L::from_fn(|i| lane(i).sim.x0[c])));
    // The lanes beyond the runs (copies of the first) are dead from the start: never recorded.
    data.live = L::mask_from_fn(|i| i < runs.len());
    let metrics = Metrics::lanes(L::from_fn(|i| lane(i).window_start), first.sim.ts);
    let mut run = Lanes { model: &model, data, metrics, stops: [None; MAX_WIDTH], steps: first.sim.steps, control };
    // One kernel for every sensor and friction: a run without either takes `None`, which
    // computes what `Ideal` and `NoFriction` compute. A kernel per combination, four per
    // instruction set, made the crate's LLVM passes five times as long (docs/performance.md).
    let friction = first.friction.as_ref().map(|_| Friction::<L>::stack(|i| lane(i).friction.as_ref().expect("one composition")));
    let mut sensors = first.sensor.as_ref().map(|_| {
        SensorLanes((0..L::WIDTH).map(|i| lane(i).sensor.clone().expect("one composition")).collect())
    });
    let finished = run.kernel(&mut sensors, &friction);
    if !finished {
        return None;
    }
    Some(
        (0..runs.len())
            .map(|i| RunRow {
                metrics: run.metrics.lane(i).summary(),
                steps: run.stops[i].map_or(run.steps, |(s, _)| s),
                divergence: run.stops[i].map(|(_, d)| d),
                completed: true,
            })
            .collect(),
    )
}

/// Runs side by side as the kernel steps them: the loop's model and data, the metrics, where
/// each lane stopped, and the batch's cancel flag.
struct Lanes<'a, L: Lane> {
    model: &'a Model<L>,
    data: Data<L>,
    metrics: Metrics<L>,
    stops: [Option<(usize, Divergence)>; MAX_WIDTH],
    steps: usize,
    control: &'a Control,
}

impl<L: Lane> Lanes<'_, L> {
    /// The closed loop of [`crate::sim::advance`] on the lanes to `steps`, in pieces between
    /// which it looks at the cancel flag; false if cancelled.
    #[inline(always)]
    fn kernel<S: Sense<L>, F: MotorFriction<L>>(&mut self, sensor: &mut S, friction: &F) -> bool {
        let stops = &mut self.stops;
        while self.data.periods < self.steps && L::any(self.data.live) {
            if self.data.periods > 0 && self.control.cancel.load(Ordering::Relaxed) {
                return false;
            }
            let until = (self.data.periods + CANCEL_CHECK).min(self.steps);
            advance(self.model, &mut self.data, sensor, friction, &mut self.metrics, until, &mut |lane, steps, d| {
                stops[lane] = Some((steps, d))
            });
        }
        true
    }
}

/// Sensor models of runs side by side, each measuring its own lane (their noise generators
/// are per run).
struct SensorLanes(Vec<Sensor>);

impl<L: Lane> Sense<L> for SensorLanes {
    #[inline]
    fn measure(&mut self, x: &States<L>) -> States<L> {
        let mut measured = [[0.0; 4]; MAX_WIDTH];
        for (i, (sensor, y)) in self.0.iter_mut().zip(&mut measured).enumerate() {
            *y = sensor.measure(&core::array::from_fn(|c| x[c].lane(i)));
        }
        core::array::from_fn(|c| L::from_fn(|i| measured[i][c]))
    }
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

