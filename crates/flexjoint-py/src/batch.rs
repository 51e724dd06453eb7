//! Batches from Python: `BatchJob` holds the runs (a base scenario with per-run overrides, or a
//! list of scenarios), runs them on a rayon pool with the GIL released, and exposes progress and
//! cancellation so that `flexjoint.simulate_batch` can show a progress bar and stop on Ctrl-C.

use std::sync::atomic::Ordering;

use flexjoint_core::batch::{self, overridden, Control, Param, RunRow, RunSource, RunSpec};
use flexjoint_core::schema::ScenarioSpec;
use flexjoint_core::ConfigError;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::metrics::{metric_values, METRIC_NAMES};
use crate::spec::{guarded, scenario_spec, spec};

/// The runs of a batch.
enum Runs {
    /// One base scenario (its model frozen), `columns[j][i]` = value of `params[j]` in run `i`;
    /// every run was checked when the job was made.
    Overrides { base: ScenarioSpec, params: Vec<Param>, columns: Vec<Vec<f64>>, len: usize },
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
                let values: Vec<f64> = columns.iter().map(|c| c[index]).collect();
                overridden(base, params, &values).map(|s| s.run_spec()).map_err(|(j, _)| ConfigError {
                    field: j.map_or("scenario", |j| params[j].path()),
                    value: f64::NAN,
                    allowed: "values the checks of BatchJob.from_overrides accepted",
                })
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

/// An override as the caller wrote it: `overrides['plant.K']`.
fn named(path: &str) -> String {
    format!("overrides['{path}']")
}

/// Checks every run of an override batch as the schema checks a scenario, naming the path and
/// the run of a refused value.
fn check_runs(base: &ScenarioSpec, params: &[Param], paths: &[String], columns: &[Vec<f64>], len: usize) -> PyResult<()> {
    let mut values = vec![0.0; params.len()];
    for i in 0..len {
        for (v, c) in values.iter_mut().zip(columns) {
            *v = c[i];
        }
        if let Err((j, message)) = overridden(base, params, &values) {
            let message = match j {
                Some(j) => format!("{}[{i}] {message}", named(&paths[j])),
                // A check between keys: named by the overridden key it starts with, if any.
                None => match paths.iter().find(|p| message.starts_with(&format!("{p} = "))) {
                    Some(p) => format!("{}[{i}]{}", named(p), &message[p.len()..]),
                    None => format!("overrides: run {i}: {message}"),
                },
            };
            return Err(PyValueError::new_err(message));
        }
    }
    Ok(())
}

#[pymethods]
impl BatchJob {
    /// A base scenario (nested dicts, as its TOML file) and, per overridden parameter path, a
    /// float64 array of one value per run (all arrays of one length; no arrays: a batch of one
    /// run). Every value is checked as a scenario key is: the error names the path and the run
    /// (`overrides['plant.K'][3] = -1.0: allowed values are finite numbers > 0`). An override
    /// of `plant.*` changes the true plant only: the controller's model stays the base's.
    #[staticmethod]
    fn from_overrides(py: Python, scenario: &Bound<PyDict>, paths: Vec<String>, columns: Vec<PyReadonlyArray1<f64>>) -> PyResult<Self> {
        guarded(|| {
            let mut base = scenario_spec(scenario)?;
            base.freeze_model();
            if paths.len() != columns.len() {
                return Err(PyValueError::new_err("overrides: one array per path"));
            }
            let mut params = Vec::with_capacity(paths.len());
            for path in &paths {
                let param = Param::parse(path).map_err(|e| PyValueError::new_err(format!("{}: {e}", named(path))))?;
                if let Some(reason) = param.unused(&base) {
                    return Err(PyValueError::new_err(format!("{}: {reason}", named(path))));
                }
                params.push(param);
            }
            let columns: Vec<Vec<f64>> = columns.iter().map(|c| c.as_array().to_vec()).collect();
            let len = columns.first().map_or(1, |c| c.len());
            if let Some((path, c)) = paths.iter().zip(&columns).find(|(_, c)| c.len() != len) {
                return Err(PyValueError::new_err(format!(
                    "{}: {} values, but the first array has {len}; all arrays must have one value per run",
                    named(path),
                    c.len()
                )));
            }
            check_runs(&base, &params, &paths, &columns, len)?;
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

    /// The typed specification of run `index` as text (Rust's `Debug` of `RunSpec`), to compare
    /// a run with the single run of a scenario (`flexjoint._core.describe_run`).
    fn describe_run(&self, index: usize) -> PyResult<String> {
        guarded(|| {
            if index >= self.runs.len() {
                return Err(PyValueError::new_err(format!("run {index} does not exist; the batch has {} runs", self.runs.len())));
            }
            self.runs.spec(index).map(|s| format!("{s:?}")).map_err(|e| PyValueError::new_err(e.to_string()))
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
