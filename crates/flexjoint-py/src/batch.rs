//! Batches from Python: `BatchJob` holds the runs (a base scenario with per-run overrides, or a
//! list of scenarios), runs them on a rayon pool with the GIL released, and exposes progress and
//! cancellation so that `flexjoint.simulate_batch` can show a progress bar and stop on Ctrl-C.

use std::sync::atomic::Ordering;

use flexjoint_core::batch::{self, Control, Param, RunRow, RunSource, RunSpec};
use flexjoint_core::ConfigError;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::metrics::{metric_values, METRIC_NAMES};
use crate::spec::{guarded, spec};

/// The runs of a batch.
enum Runs {
    /// One base spec, `columns[j][i]` = value of `params[j]` in run `i`.
    Overrides { base: RunSpec, params: Vec<Param>, columns: Vec<Vec<f64>>, len: usize },
    /// One spec per run.
    List(Vec<RunSpec>),
}

impl RunSource for Runs {
    fn len(&self) -> usize {
        match self {
            Runs::Overrides { len, .. } => *len,
            Runs::List(specs) => specs.len(),
        }
    }
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        match self {
            Runs::Overrides { base, params, columns, .. } => {
                let mut spec = *base;
                for (param, column) in params.iter().zip(columns) {
                    param.set(&mut spec, column[index])?;
                }
                Ok(spec)
            }
            Runs::List(specs) => Ok(specs[index]),
        }
    }
}

/// A batch of runs, checked at construction. Run it once with `run`; `done` and `cancel` may be
/// called from another thread meanwhile.
#[pyclass(module = "flexjoint._core", frozen)]
pub struct BatchJob {
    runs: Runs,
    control: Control,
}

/// Checks every run (GIL released: this builds every controller once).
fn checked(py: Python, runs: Runs) -> PyResult<BatchJob> {
    py.allow_threads(|| batch::validate(&runs)).map_err(|e| PyValueError::new_err(format!("run {}: {}", e.run, e.error)))?;
    Ok(BatchJob { runs, control: Control::default() })
}

#[pymethods]
impl BatchJob {
    /// A base scenario dict and, per overridden parameter path, a float64 array of one value
    /// per run (all arrays of one length; no arrays: a batch of one run).
    #[staticmethod]
    fn from_overrides(py: Python, scenario: &Bound<PyDict>, paths: Vec<String>, columns: Vec<PyReadonlyArray1<f64>>) -> PyResult<Self> {
        guarded(|| {
            let base = spec(scenario)?;
            if paths.len() != columns.len() {
                return Err(PyValueError::new_err("overrides: one array per path"));
            }
            let mut params = Vec::with_capacity(paths.len());
            for path in &paths {
                params.push(Param::parse(path).ok_or_else(|| {
                    PyValueError::new_err(format!("overrides[{path:?}]: not a parameter that can vary within a batch"))
                })?);
            }
            let columns: Vec<Vec<f64>> = columns.iter().map(|c| c.as_array().to_vec()).collect();
            let len = columns.first().map_or(1, |c| c.len());
            if let Some((path, c)) = paths.iter().zip(&columns).find(|(_, c)| c.len() != len) {
                return Err(PyValueError::new_err(format!(
                    "overrides[{path:?}]: {} values, but the first array has {len}; all arrays must have one value per run",
                    c.len()
                )));
            }
            checked(py, Runs::Overrides { base, params, columns, len })
        })
    }

    /// One scenario dict per run.
    #[staticmethod]
    fn from_list(py: Python, scenarios: &Bound<PyList>) -> PyResult<Self> {
        guarded(|| {
            let mut specs = Vec::with_capacity(scenarios.len());
            for (i, s) in scenarios.iter().enumerate() {
                let dict = s.downcast::<PyDict>().map_err(|_| PyValueError::new_err(format!("scenarios[{i}]: expected a dict")))?;
                specs.push(spec(dict).map_err(|e| PyValueError::new_err(format!("run {i}: {e}")))?);
            }
            checked(py, Runs::List(specs))
        })
    }

    /// Number of runs.
    fn __len__(&self) -> usize {
        self.runs.len()
    }

    /// Runs finished so far.
    fn done(&self) -> usize {
        self.control.done.load(Ordering::Relaxed)
    }

    /// Asks the running batch to stop; runs not finished come back with `completed = False`.
    fn cancel(&self) {
        self.control.cancel.store(true, Ordering::Relaxed);
    }

    /// Runs every run on `threads` threads (0: one per core), GIL released. Returns a dict of
    /// numpy arrays, one entry per run: the metrics, `steps`, `completed`, `diverged`,
    /// `divergence_t`, `divergence_value` and `divergence_signal` (a list; "" if none).
    #[pyo3(signature = (threads = 0))]
    fn run<'py>(&self, py: Python<'py>, threads: usize) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let mut rows = vec![RunRow::default(); self.runs.len()];
            py.allow_threads(|| batch::run_batch_threads(&self.runs, &mut rows, &self.control, threads))
                .map_err(|e| PyRuntimeError::new_err(format!("could not start {threads} threads: {e}")))?;
            rows_to_dict(py, &rows)
        })
    }
}

fn rows_to_dict<'py>(py: Python<'py>, rows: &[RunRow]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let metric = |f: fn(&RunRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let values: Vec<[f64; 9]> = rows.iter().map(|r| metric_values(&r.metrics)).collect();
    for (i, name) in METRIC_NAMES.iter().enumerate() {
        d.set_item(name, values.iter().map(|v| v[i]).collect::<Vec<f64>>().into_pyarray(py))?;
    }
    d.set_item("steps", rows.iter().map(|r| r.steps as i64).collect::<Vec<i64>>().into_pyarray(py))?;
    d.set_item("completed", rows.iter().map(|r| r.completed).collect::<Vec<bool>>().into_pyarray(py))?;
    d.set_item("diverged", rows.iter().map(|r| r.divergence.is_some()).collect::<Vec<bool>>().into_pyarray(py))?;
    d.set_item("divergence_t", metric(|r| r.divergence.map_or(f64::NAN, |d| d.t)).into_pyarray(py))?;
    d.set_item("divergence_value", metric(|r| r.divergence.map_or(f64::NAN, |d| d.value)).into_pyarray(py))?;
    let signals: Vec<&str> = rows.iter().map(|r| r.divergence.map_or("", |d| d.signal)).collect();
    d.set_item("divergence_signal", signals)?;
    Ok(d)
}
