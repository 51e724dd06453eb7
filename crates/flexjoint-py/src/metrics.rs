//! The core's bookkeeping of a closed loop, for loops that run outside the core: a plant backend
//! stepped from Python (`flexjoint.backends.run_loop`), a hardware loop, a log to score. They
//! get the metrics accumulator (`metrics.rs`), the divergence rule of `sim.rs` and the
//! evaluation of a scenario's signals (`signal.rs`, `disturbance.rs`) from here, so that such a
//! run is measured, stopped and disturbed by the same code as the built-in simulator.

use flexjoint_core::disturbance::SharedSines;
use flexjoint_core::error::{finite, positive};
use flexjoint_core::sim::{Divergence, Recorder, Sample, TrajectoryLog};
use flexjoint_core::sim::SIGNAL_NAMES;
use flexjoint_core::{ControlOutput, Metrics, MetricsSummary, Signal, State};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::spec::config_error;

pub use flexjoint_core::metrics::METRIC_NAMES;

/// The values of a summary in the order of [`METRIC_NAMES`].
pub fn metric_values(m: &MetricsSummary) -> [f64; 9] {
    m.values()
}

/// A summary as a dict keyed by [`METRIC_NAMES`].
pub fn metrics_dict<'py>(py: Python<'py>, m: &MetricsSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, value) in METRIC_NAMES.iter().zip(metric_values(m)) {
        d.set_item(name, value)?;
    }
    Ok(d)
}

/// A divergence as the dict `simulate` returns: t, signal, value.
pub fn divergence_dict<'py>(py: Python<'py>, d: &Divergence) -> PyResult<Bound<'py, PyDict>> {
    let div = PyDict::new(py);
    div.set_item("t", d.t)?;
    div.set_item("signal", d.signal)?;
    div.set_item("value", d.value)?;
    Ok(div)
}

/// The controller signals the log keeps, in the order of [`TrajectoryLog::NAMES`] after t and
/// the state.
const OUTPUT_NAMES: [&str; 8] = ["q_d", "th_d", "tau", "u0", "u_d", "tau_m", "sigma", "dhat"];

fn control_output(values: [f64; 8]) -> ControlOutput {
    let [q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat] = values;
    ControlOutput { q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat }
}

/// The metrics accumulator of the core (`flexjoint_core::Metrics`), fed one control period at a
/// time (`record`) or a block of periods (`record_columns`).
#[pyclass(name = "Metrics", module = "flexjoint._core")]
pub struct PyMetrics {
    metrics: Metrics,
    /// Periods recorded (the sample's k).
    periods: usize,
}

#[pymethods]
impl PyMetrics {
    /// `window_start` [s] is `sim.metrics_from` (the window is t >= window_start), `ts` the
    /// control period `sim.Ts` [s].
    #[new]
    fn new(window_start: f64, ts: f64) -> PyResult<Self> {
        finite("sim.metrics_from", window_start).map_err(config_error)?;
        positive("sim.Ts", ts).map_err(config_error)?;
        Ok(PyMetrics { metrics: Metrics::new(window_start, ts), periods: 0 })
    }

    /// Records the period at time `t`: the state `x` = (q, dq, th, dth) measured at `t` and the
    /// controller's signals of that period (a dict with the keys of `Controller.last`: q_d,
    /// th_d, tau, u0, u_d, tau_m, sigma, dhat; other keys are ignored).
    fn record(&mut self, t: f64, x: State, out: &Bound<PyDict>) -> PyResult<()> {
        let mut values = [0.0; 8];
        for (value, name) in values.iter_mut().zip(OUTPUT_NAMES) {
            let item = out.get_item(name)?.ok_or_else(|| PyValueError::new_err(format!("out[{name:?}]: missing")))?;
            *value = item.extract().map_err(|e| PyValueError::new_err(format!("out[{name:?}]: {e}")))?;
        }
        self.metrics.record(&Sample { k: self.periods, t, x: &x, out: &control_output(values), live: true });
        self.periods += 1;
        Ok(())
    }

    /// Records a block of consecutive periods given as columns: a dict with the 13 columns of a
    /// log (`SimulationResult.columns`: t, q, dq, th, dth, q_d, th_d, tau, u0, u_d, tau_m,
    /// sigma, dhat), float64 arrays of one length, one row per control period (an undecimated
    /// log: the metrics count periods).
    fn record_columns(&mut self, columns: &Bound<PyDict>) -> PyResult<()> {
        let mut arrays = Vec::with_capacity(TrajectoryLog::NAMES.len());
        for name in TrajectoryLog::NAMES {
            let item = columns.get_item(name)?.ok_or_else(|| PyValueError::new_err(format!("columns[{name:?}]: missing")))?;
            let array: PyReadonlyArray1<f64> =
                item.extract().map_err(|e| PyValueError::new_err(format!("columns[{name:?}]: expected a 1-D float64 array ({e})")))?;
            arrays.push(array);
        }
        let views: Vec<_> = arrays.iter().map(|a| a.as_array()).collect();
        let rows = views[0].len();
        if let Some((name, v)) = TrajectoryLog::NAMES.iter().zip(&views).find(|(_, v)| v.len() != rows) {
            return Err(PyValueError::new_err(format!("columns[{name:?}]: {} rows, but t has {rows}; all columns must have one row per period", v.len())));
        }
        // Row i of all 13 columns at once.
        #[allow(clippy::needless_range_loop)]
        for i in 0..rows {
            let x = [views[1][i], views[2][i], views[3][i], views[4][i]];
            let out = control_output(core::array::from_fn(|j| views[5 + j][i]));
            self.metrics.record(&Sample { k: self.periods, t: views[0][i], x: &x, out: &out, live: true });
            self.periods += 1;
        }
        Ok(())
    }

    /// Periods recorded so far.
    #[getter]
    fn periods(&self) -> usize {
        self.periods
    }

    /// The metrics so far, keyed by `METRIC_NAMES` (NaN for a window with no period yet).
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metrics_dict(py, &self.metrics.summary())
    }
}

/// The divergence rule of the core's loop (`sim.rs`), for a loop run outside it. Each period
/// k: the torque tau_m is checked before the period is recorded, and the state after the
/// plant's step, at t_{k+1}. A value v is fine when |v| <= max_abs, which NaN is not; a state's
/// signal is the first of q, dq, th, dth that is not fine.
#[pyclass(name = "DivergenceCheck", module = "flexjoint._core", frozen)]
pub struct DivergenceCheck {
    max_abs: f64,
    ts: f64,
}

#[pymethods]
impl DivergenceCheck {
    /// `max_abs` is `sim.max_abs`, `ts` the control period `sim.Ts` [s].
    #[new]
    fn new(max_abs: f64, ts: f64) -> PyResult<Self> {
        positive("sim.max_abs", max_abs).map_err(config_error)?;
        positive("sim.Ts", ts).map_err(config_error)?;
        Ok(DivergenceCheck { max_abs, ts })
    }

    /// None if the torque of period `k` is fine, else the divergence {t, signal, value} at
    /// t_k = k Ts.
    fn torque<'py>(&self, py: Python<'py>, k: usize, tau_m: f64) -> PyResult<Option<Bound<'py, PyDict>>> {
        if tau_m.abs() <= self.max_abs {
            return Ok(None);
        }
        let t = k as f64 * self.ts;
        divergence_dict(py, &Divergence { t, signal: SIGNAL_NAMES[4], value: tau_m }).map(Some)
    }

    /// None if the state `x` = (q, dq, th, dth) after `periods` periods is fine, else the
    /// divergence at t = periods Ts.
    fn state<'py>(&self, py: Python<'py>, periods: usize, x: State) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(i) = x.iter().position(|v| !(v.abs() <= self.max_abs)) else { return Ok(None) };
        let t = periods as f64 * self.ts;
        divergence_dict(py, &Divergence { t, signal: SIGNAL_NAMES[i], value: x[i] }).map(Some)
    }
}

/// The scenario's signals by their keys.
fn signal_field(field: &str) -> PyResult<&'static str> {
    const FIELDS: [&str; 3] = ["reference.q_d", "disturbance.tau_f", "disturbance.tau_ext"];
    FIELDS.into_iter().find(|f| *f == field).ok_or_else(|| {
        PyValueError::new_err(format!("field = {field:?}: allowed values are {}", FIELDS.join(", ")))
    })
}

/// One signal of a scenario evaluated by the core (`flexjoint_core::Signal`): read from the
/// scenario through the schema, as for a run.
#[pyclass(name = "Signal", module = "flexjoint._core", frozen)]
pub struct PySignal {
    signal: Signal,
}

#[pymethods]
impl PySignal {
    /// The signal `field` (reference.q_d, disturbance.tau_f or disturbance.tau_ext) of a
    /// scenario given as its TOML tables (`Scenario.to_toml_dict()`).
    #[new]
    fn new(scenario: &Bound<PyDict>, field: &str) -> PyResult<Self> {
        let field = signal_field(field)?;
        Ok(PySignal { signal: *crate::spec::scenario_spec(scenario)?.signal(field) })
    }

    /// The value at `t` [s].
    fn value(&self, t: f64) -> f64 {
        self.signal.value(t)
    }

    /// The time derivative at `t` (a step contributes 0).
    fn derivative(&self, t: f64) -> f64 {
        self.signal.derivative(t)
    }

    /// The values at the times of `t`, a float64 array.
    fn values<'py>(&self, py: Python<'py>, t: PyReadonlyArray1<f64>) -> Bound<'py, PyArray1<f64>> {
        t.as_array().iter().map(|&t| self.signal.value(t)).collect::<Vec<f64>>().into_pyarray(py)
    }
}

/// Both disturbance torques of a scenario, evaluated as the core's loop evaluates them at every
/// RK4 stage (`SharedSines`): a plant backend applies the same torques, bit for bit, as the
/// built-in simulator at the same times.
#[pyclass(name = "Disturbances", module = "flexjoint._core", frozen)]
pub struct PyDisturbances {
    sines: SharedSines,
}

#[pymethods]
impl PyDisturbances {
    /// From a scenario given as its TOML tables (`Scenario.to_toml_dict()`).
    #[new]
    fn new(scenario: &Bound<PyDict>) -> PyResult<Self> {
        Ok(PyDisturbances { sines: SharedSines::new(&crate::spec::spec(scenario)?.disturbances) })
    }

    /// (tau_f(t), tau_ext(t)) [N m].
    fn at<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.sines.at(t))
    }
}

/// Adds this module's names to `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("METRIC_NAMES", PyTuple::new(m.py(), METRIC_NAMES)?)?;
    m.add("LOG_COLUMNS", PyTuple::new(m.py(), TrajectoryLog::NAMES)?)?;
    m.add_class::<PyMetrics>()?;
    m.add_class::<DivergenceCheck>()?;
    m.add_class::<PySignal>()?;
    m.add_class::<PyDisturbances>()?;
    Ok(())
}
