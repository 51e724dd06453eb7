//! Batches of chain runs from Python (`flexjoint.simulate_batch` of scenarios with
//! `[[joints]]`): `ChainBatchJob` holds one read chain scenario per run, runs them on a rayon
//! pool with the GIL released (`flexjoint_core::chain::batch`), and exposes progress and
//! cancellation as `BatchJob` does.

use std::sync::atomic::Ordering;

use flexjoint_core::batch::Control;
use flexjoint_core::chain::batch::{run_chains_threads, ChainRow, ChainSource};
use flexjoint_core::chain::closed_loop::ChainLoop;
use flexjoint_core::chain::ChainError;
use flexjoint_core::schema::joints::{read_chain, ChainScenario};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::metrics::{metric_values, METRIC_NAMES};
use crate::spec::{guarded, Dict};

/// One read scenario per run; each run's loop is built when it runs.
struct Scenarios(Vec<ChainScenario>);

impl ChainSource for Scenarios {
    fn len(&self) -> usize {
        self.0.len()
    }
    fn chain_loop(&self, run: usize) -> Result<ChainLoop, ChainError> {
        let s = &self.0[run];
        ChainLoop::new(s.chain, &s.transmissions, &s.joints)
    }
}

/// A batch of chain runs, checked at construction. Run it once with `run`; `done` and `cancel`
/// may be called from another thread meanwhile.
#[pyclass(module = "flexjoint._core", frozen)]
pub struct ChainBatchJob {
    runs: Scenarios,
    control: Control,
}

#[pymethods]
impl ChainBatchJob {
    /// One scenario dict (with `[[joints]]`) per run, each read and checked as a run would
    /// (errors: `run 3: joints[1].K = -1.0: ...`).
    #[staticmethod]
    fn from_list(scenarios: &Bound<PyList>) -> PyResult<Self> {
        guarded(|| {
            let mut runs = Vec::with_capacity(scenarios.len());
            for (i, s) in scenarios.iter().enumerate() {
                let dict = s.downcast::<PyDict>().map_err(|_| PyValueError::new_err(format!("scenarios[{i}]: expected a dict")))?;
                let read = read_chain(&Dict(dict.clone())).map_err(|e| PyValueError::new_err(format!("run {i}: {e}")))?;
                ChainLoop::new(read.chain, &read.transmissions, &read.joints).map_err(|e| PyValueError::new_err(format!("run {i}: {e}")))?;
                runs.push(read);
            }
            Ok(ChainBatchJob { runs: Scenarios(runs), control: Control::default() })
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

    /// Runs every run on `threads` threads (0: one per core), GIL released. Returns a dict:
    /// `n_joints` (per run), each metric as a (runs, most joints) array (NaN past a run's
    /// joints and for unfinished runs), `steps`, `completed`, `diverged`, `divergence_joint`
    /// (-1 if none), `divergence_t`, `divergence_value` and `divergence_signal` (a list).
    #[pyo3(signature = (threads = 0))]
    fn run<'py>(&self, py: Python<'py>, threads: usize) -> PyResult<Bound<'py, PyDict>> {
        guarded(|| {
            let mut rows = vec![ChainRow::default(); self.runs.len()];
            py.allow_threads(|| run_chains_threads(&self.runs, &mut rows, &self.control, threads))
                .map_err(|e| PyRuntimeError::new_err(format!("could not start {threads} threads: {e}")))?;
            let n_joints: Vec<usize> = self.runs.0.iter().map(|s| s.chain.n()).collect();
            rows_to_dict(py, &rows, &n_joints)
        })
    }
}

/// Metric `m` of every run and joint as a (runs, joints) array.
fn metric_table<'py>(py: Python<'py>, rows: &[ChainRow], n_joints: &[usize], m: usize) -> Bound<'py, PyArray2<f64>> {
    let joints = n_joints.iter().copied().max().unwrap_or(0);
    Array2::from_shape_fn((rows.len(), joints), |(run, joint)| {
        let row = &rows[run];
        if row.completed && joint < n_joints[run] { metric_values(&row.metrics[joint])[m] } else { f64::NAN }
    })
    .into_pyarray(py)
}

fn rows_to_dict<'py>(py: Python<'py>, rows: &[ChainRow], n_joints: &[usize]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_joints", n_joints.iter().map(|&n| n as i64).collect::<Vec<i64>>().into_pyarray(py))?;
    for (m, name) in METRIC_NAMES.iter().enumerate() {
        d.set_item(name, metric_table(py, rows, n_joints, m))?;
    }
    let divergence = |f: fn(&(usize, flexjoint_core::sim::Divergence)) -> f64| rows.iter().map(|r| r.divergence.as_ref().map_or(f64::NAN, f)).collect::<Vec<f64>>();
    d.set_item("steps", rows.iter().map(|r| r.steps as i64).collect::<Vec<i64>>().into_pyarray(py))?;
    d.set_item("completed", rows.iter().map(|r| r.completed).collect::<Vec<bool>>().into_pyarray(py))?;
    d.set_item("diverged", rows.iter().map(|r| r.divergence.is_some()).collect::<Vec<bool>>().into_pyarray(py))?;
    d.set_item("divergence_joint", rows.iter().map(|r| r.divergence.map_or(-1, |(j, _)| j as i64)).collect::<Vec<i64>>().into_pyarray(py))?;
    d.set_item("divergence_t", divergence(|(_, d)| d.t).into_pyarray(py))?;
    d.set_item("divergence_value", divergence(|(_, d)| d.value).into_pyarray(py))?;
    let signals: Vec<&str> = rows.iter().map(|r| r.divergence.map_or("", |(_, d)| d.signal)).collect();
    d.set_item("divergence_signal", signals)?;
    Ok(d)
}
