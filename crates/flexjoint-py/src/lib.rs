//! Thin PyO3 bindings of flexjoint-core: a scenario (nested dicts, as its TOML file, read by
//! the core's schema) goes in, numpy arrays and plain dicts come out. The simulation runs
//! with the GIL released, in chunks, so that Ctrl-C stops it; a Rust panic is caught and raised
//! as `RuntimeError`, never a crash.

mod batch;
mod chain;
mod chain_batch;
mod chain_controller;
mod elementary;
mod metrics;
mod spec;

use flexjoint_core::batch::RunSpec;
use flexjoint_core::friction::{Friction, MotorFriction, NoFriction};
use flexjoint_core::sensor::{Ideal, Sense, Sensor, SensorParams};
use flexjoint_core::sim::{advance_with, Recorder, RunProgress, SimOutcome, TrajectoryLog};
use flexjoint_core::{ControlOutput, Controller, FaultStatus, GuardedController, GuardedOutput, Metrics};
use metrics::{divergence_dict, metrics_dict};
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PySlice};
use spec::{config_error, guard_params, guarded, realism, spec};

/// Work a single run does with the GIL released before it looks at Python again (for a pending
/// Ctrl-C and to report progress), in units of one RK4 step; a period counts its substeps plus
/// one for the controller and the log. A chunk of 2^18 units took 10-50 ms here (a fresh log's
/// first touch of its pages included), so Ctrl-C stops a run well within a tenth of a second,
/// and the look itself (microseconds) costs nothing measurable. A run of the paper's 10^5
/// periods is one chunk.
const WORK_PER_CHUNK: usize = 1 << 18;

/// How a single run is cut: periods per chunk, and whom to tell after each.
struct Chunks<'a, 'py> {
    periods: usize,
    progress: Option<&'a Bound<'py, PyAny>>,
}

impl Chunks<'_, '_> {
    /// Chunks of about [`WORK_PER_CHUNK`] (one period at least), unless the caller fixed the
    /// periods per chunk (`requested` > 0).
    fn periods_for(requested: usize, substeps: usize) -> usize {
        match requested {
            0 => (WORK_PER_CHUNK / (substeps + 1)).max(1),
            n => n,
        }
    }
}

/// Runs `spec` chunk by chunk with the GIL released. Between chunks it takes the GIL back,
/// raises a pending Ctrl-C as `KeyboardInterrupt` and calls `progress(periods_done,
/// periods_total)`; the chunks give the results of one uninterrupted run, bit for bit.
fn run_in_chunks<S: Sense + Send, F: MotorFriction + Sync, R: Recorder + Send>(
    py: Python,
    spec: &RunSpec,
    controller: &mut Controller,
    sensor: &mut S,
    friction: &F,
    recorder: &mut R,
    chunks: &Chunks,
) -> PyResult<SimOutcome> {
    let (plant, sim, d) = (&spec.plant, &spec.sim, &spec.disturbances);
    let mut progress = RunProgress::start(sim);
    while !progress.is_finished(sim) {
        let until = progress.periods.saturating_add(chunks.periods);
        py.allow_threads(|| advance_with(plant, controller, sim, d, sensor, friction, recorder, &mut progress, until));
        py.check_signals()?;
        if let Some(report) = chunks.progress {
            report.call1((progress.periods, sim.steps))?;
        }
    }
    Ok(progress.outcome())
}

/// One run with the scenario's sensor and friction; the ideal case takes the plain loop.
fn run_realistic<R: Recorder + Send>(
    py: Python,
    spec: &RunSpec,
    realism: &(SensorParams, Option<Friction>),
    controller: &mut Controller,
    recorder: &mut R,
    chunks: &Chunks,
) -> PyResult<SimOutcome> {
    let (sensor, friction) = realism;
    match (*sensor == SensorParams::IDEAL, friction) {
        (true, None) => run_in_chunks(py, spec, controller, &mut Ideal, &NoFriction, recorder, chunks),
        (true, Some(f)) => run_in_chunks(py, spec, controller, &mut Ideal, f, recorder, chunks),
        (false, None) => {
            let mut sensor = Sensor::new(*sensor).map_err(config_error)?;
            run_in_chunks(py, spec, controller, &mut sensor, &NoFriction, recorder, chunks)
        }
        (false, Some(f)) => {
            let mut sensor = Sensor::new(*sensor).map_err(config_error)?;
            run_in_chunks(py, spec, controller, &mut sensor, f, recorder, chunks)
        }
    }
}

fn output_dict<'py>(py: Python<'py>, o: &ControlOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [("q_d", o.q_d), ("th_d", o.th_d), ("tau", o.tau), ("u0", o.u0), ("u_d", o.u_d), ("tau_m", o.tau_m), ("sigma", o.sigma), ("dhat", o.dhat)] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// Runs one scenario. Returns a dict: `columns` (name -> numpy array, every `decimate`-th
/// period; empty when `log` is false), `metrics`, `steps` and `divergence` (None or a dict with
/// t, signal, value). `progress(periods_done, periods_total)`, if given, is called after each
/// chunk of the run; `chunk_periods` > 0 fixes the periods per chunk (tests), 0 sizes the
/// chunks by their work. Ctrl-C raises `KeyboardInterrupt` within a chunk.
#[pyfunction]
#[pyo3(signature = (scenario, log = true, decimate = 1, progress = None, chunk_periods = 0))]
fn simulate<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyDict>,
    log: bool,
    decimate: usize,
    progress: Option<Bound<'py, PyAny>>,
    chunk_periods: usize,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let spec = spec(scenario)?;
        let realism = realism(scenario)?;
        let mut controller = Controller::new(&spec.controller).map_err(config_error)?;
        let rows = if log { spec.sim.steps } else { 0 };
        let mut recorder = (Metrics::new(spec.window_start, spec.sim.ts), TrajectoryLog::new(rows, decimate));
        let chunks = Chunks { periods: Chunks::periods_for(chunk_periods, spec.sim.substeps), progress: progress.as_ref() };
        let outcome = if log {
            run_realistic(py, &spec, &realism, &mut controller, &mut recorder, &chunks)
        } else {
            run_realistic(py, &spec, &realism, &mut controller, &mut recorder.0, &chunks)
        }?;
        let result = PyDict::new(py);
        let columns = PyDict::new(py);
        if log {
            // The log's one buffer becomes one (13, capacity) array without a copy; each column
            // is a view of its recorded rows.
            let (capacity, len) = (recorder.1.capacity(), recorder.1.len());
            let all = recorder.1.into_buffer().into_pyarray(py).reshape([TrajectoryLog::NAMES.len(), capacity])?;
            for (c, name) in TrajectoryLog::NAMES.iter().enumerate() {
                let rows = PySlice::new(py, 0, len as isize, 1);
                columns.set_item(name, all.as_any().get_item((c, rows))?)?;
            }
        }
        result.set_item("columns", columns)?;
        result.set_item("metrics", metrics_dict(py, &recorder.0.summary())?)?;
        result.set_item("steps", outcome.steps)?;
        result.set_item("divergence", outcome.divergence.map(|d| divergence_dict(py, &d)).transpose()?)?;
        Ok(result)
    })
}

/// The per-step controller for users who run their own loop: the fault-safe step
/// (`GuardedController`) with the scenario's `safety` table.
#[pyclass(name = "CoreController", module = "flexjoint._core")]
struct CoreController {
    controller: GuardedController,
    last: GuardedOutput,
}

const NO_STEP: GuardedOutput = GuardedOutput { out: ControlOutput { q_d: 0.0, th_d: 0.0, tau: 0.0, u0: 0.0, u_d: 0.0, tau_m: 0.0, sigma: 0.0, dhat: 0.0 }, status: FaultStatus::Ok };

#[pymethods]
impl CoreController {
    #[new]
    fn new(scenario: &Bound<PyDict>) -> PyResult<Self> {
        guarded(|| {
            let spec = spec(scenario)?;
            let guard = guard_params(scenario)?;
            let controller = GuardedController::new(&spec.controller, &guard).map_err(config_error)?;
            Ok(CoreController { controller, last: NO_STEP })
        })
    }

    /// Back to the initial state and no fault: the next step is t0 (filters at rest, sigma = 0).
    fn reset(&mut self) {
        self.controller.reset();
        self.last = NO_STEP;
    }

    /// One control period; returns tau_m [N m], always finite (see `status`).
    fn step(&mut self, t: f64, q: f64, dq: f64, th: f64, dth: f64) -> PyResult<f64> {
        guarded(|| {
            self.last = self.controller.step(t, &[q, dq, th, dth]);
            Ok(self.last.out.tau_m)
        })
    }

    /// The latched fault as its code (0 ok, 1 bad measurement, 2 bad time, 3 bad signal).
    fn status(&self) -> u32 {
        self.controller.status() as u32
    }

    /// The signals of the last step (q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat) and its
    /// status code (0-4).
    fn last<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = output_dict(py, &self.last.out)?;
        d.set_item("status", self.last.status as u32)?;
        Ok(d)
    }

    /// The discretised DOB filters as {"Q": (A, B, C, D), "QGinv": (A, B, C, D)}, or None.
    fn dob_filters<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        dob_filters_dict(py, self.controller.controller())
    }
}

/// A controller's discretised DOB filters as {"Q": (A, B, C, D), "QGinv": (A, B, C, D)}, or
/// None without a DOB.
pub(crate) fn dob_filters_dict<'py>(py: Python<'py>, controller: &Controller) -> PyResult<Option<Bound<'py, PyDict>>> {
    let Some(dob) = controller.dob() else { return Ok(None) };
    let (q, q_gn_inv) = dob.filters();
    let d = PyDict::new(py);
    for (name, f) in [("Q", q), ("QGinv", q_gn_inv)] {
        let n = f.n;
        let a: Vec<Vec<f64>> = (0..n).map(|i| f.a[i][..n].to_vec()).collect();
        d.set_item(name, (a, f.b[..n].to_vec(), f.c[..n].to_vec(), f.d))?;
    }
    Ok(Some(d))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The numpy crate looks numpy's C API up on first use, by an import that runs Python code;
    // a Ctrl-C pending at that moment (the first run's results being handed over) failed the
    // import and the crate panicked. Looked up here, at import, it is never looked up again.
    drop(Vec::<f64>::new().into_pyarray(m.py()));
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<CoreController>()?;
    m.add_class::<batch::BatchJob>()?;
    m.add_class::<chain_batch::ChainBatchJob>()?;
    m.add_class::<chain_controller::CoreChainController>()?;
    m.add_function(wrap_pyfunction!(elementary::elementary, m)?)?;
    m.add_function(wrap_pyfunction!(chain::chain_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(chain::simulate_chain, m)?)?;
    m.add_function(wrap_pyfunction!(chain::check_chain, m)?)?;
    m.add_function(wrap_pyfunction!(spec::schema, m)?)?;
    m.add_function(wrap_pyfunction!(spec::check_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(spec::describe_run, m)?)?;
    m.add_function(wrap_pyfunction!(spec::number_kind, m)?)?;
    m.add_function(wrap_pyfunction!(spec::run_parts, m)?)?;
    metrics::register(m)?;
    Ok(())
}
