//! Thin PyO3 bindings of flexjoint-core: a validated scenario (a dict built by
//! `flexjoint.scenario`) goes in, numpy arrays and plain dicts come out. The simulation runs
//! with the GIL released; a Rust panic is caught and raised as `RuntimeError`, never a crash.

mod batch;
mod spec;

use flexjoint_core::sim::TrajectoryLog;
use flexjoint_core::{run, ControlOutput, Controller, Metrics, MetricsSummary};
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PySlice};
use flexjoint_core::batch::RunSpec;
use flexjoint_core::friction::{Friction, NoFriction};
use flexjoint_core::sensor::{Ideal, Sensor, SensorParams};
use flexjoint_core::sim::{run_with, Recorder, SimOutcome};
use spec::{config_error, guarded, realism, spec};

/// One run with the scenario's sensor and friction; the ideal case takes the plain loop.
fn run_realistic<R: Recorder>(
    spec: &RunSpec,
    realism: &(SensorParams, Option<Friction>),
    controller: &mut Controller,
    recorder: &mut R,
) -> PyResult<SimOutcome> {
    let (sensor, friction) = realism;
    let (plant, sim, d) = (&spec.plant, &spec.sim, &spec.disturbances);
    Ok(match (*sensor == SensorParams::IDEAL, friction) {
        (true, None) => run(plant, controller, sim, d, recorder),
        (true, Some(f)) => run_with(plant, controller, sim, d, &mut Ideal, f, recorder),
        (false, None) => run_with(plant, controller, sim, d, &mut Sensor::new(*sensor).map_err(config_error)?, &NoFriction, recorder),
        (false, Some(f)) => run_with(plant, controller, sim, d, &mut Sensor::new(*sensor).map_err(config_error)?, f, recorder),
    })
}

fn output_dict<'py>(py: Python<'py>, o: &ControlOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [("q_d", o.q_d), ("th_d", o.th_d), ("tau", o.tau), ("u0", o.u0), ("u_d", o.u_d), ("tau_m", o.tau_m), ("sigma", o.sigma), ("dhat", o.dhat)] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

pub(crate) fn metrics_dict<'py>(py: Python<'py>, m: &MetricsSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [
        ("rms_e", m.rms_e), ("max_e", m.max_e), ("iae", m.iae), ("peak_tau_m", m.peak_tau_m), ("tv_tau_m", m.tv_tau_m),
        ("rms_track", m.rms_track), ("max_sigma", m.max_sigma), ("tv_th_d", m.tv_th_d), ("window", m.window),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// Runs one scenario. Returns a dict: `columns` (name -> numpy array, every `decimate`-th
/// period; empty when `log` is false), `metrics`, `steps` and `divergence` (None or a dict with
/// t, signal, value).
#[pyfunction]
#[pyo3(signature = (scenario, log = true, decimate = 1))]
fn simulate<'py>(py: Python<'py>, scenario: &Bound<'py, PyDict>, log: bool, decimate: usize) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let spec = spec(scenario)?;
        let realism = realism(scenario)?;
        let mut controller = Controller::new(&spec.controller).map_err(config_error)?;
        let rows = if log { spec.sim.steps } else { 0 };
        let mut recorder = (Metrics::new(spec.window_start, spec.sim.ts), TrajectoryLog::new(rows, decimate));
        let outcome = py.allow_threads(|| {
            if log {
                run_realistic(&spec, &realism, &mut controller, &mut recorder)
            } else {
                run_realistic(&spec, &realism, &mut controller, &mut recorder.0)
            }
        })?;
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
        match outcome.divergence {
            None => result.set_item("divergence", py.None())?,
            Some(d) => {
                let div = PyDict::new(py);
                div.set_item("t", d.t)?;
                div.set_item("signal", d.signal)?;
                div.set_item("value", d.value)?;
                result.set_item("divergence", div)?;
            }
        }
        Ok(result)
    })
}

/// The per-step controller for users who run their own loop.
#[pyclass(name = "CoreController", module = "flexjoint._core")]
struct CoreController {
    controller: Controller,
    last: ControlOutput,
}

#[pymethods]
impl CoreController {
    #[new]
    fn new(scenario: &Bound<PyDict>) -> PyResult<Self> {
        guarded(|| {
            let spec = spec(scenario)?;
            Ok(CoreController { controller: Controller::new(&spec.controller).map_err(config_error)?, last: ControlOutput::default() })
        })
    }

    /// Back to the initial state: the next step is t0 (filters at rest, sigma = 0).
    fn reset(&mut self) {
        self.controller.reset();
        self.last = ControlOutput::default();
    }

    /// One control period; returns tau_m [N m].
    fn step(&mut self, t: f64, q: f64, dq: f64, th: f64, dth: f64) -> PyResult<f64> {
        guarded(|| {
            self.last = self.controller.step(t, &[q, dq, th, dth]);
            Ok(self.last.tau_m)
        })
    }

    /// The signals of the last step (q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat).
    fn last<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        output_dict(py, &self.last)
    }

    /// The discretised DOB filters as {"Q": (A, B, C, D), "QGinv": (A, B, C, D)}, or None.
    fn dob_filters<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(dob) = self.controller.dob() else { return Ok(None) };
        let (q, q_gn_inv) = dob.filters();
        let d = PyDict::new(py);
        for (name, f) in [("Q", q), ("QGinv", q_gn_inv)] {
            let n = f.n;
            let a: Vec<Vec<f64>> = (0..n).map(|i| f.a[i][..n].to_vec()).collect();
            d.set_item(name, (a, f.b[..n].to_vec(), f.c[..n].to_vec(), f.d))?;
        }
        Ok(Some(d))
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<CoreController>()?;
    m.add_class::<batch::BatchJob>()?;
    Ok(())
}
