//! Chains of n joints (`flexjoint_core::chain`) for Python: the rigid-body dynamics at one state
//! (M(q), C(q, q') q' + g(q), g(q), inverse and forward dynamics; for analysis and the tests
//! against Pinocchio), and the closed loop of a scenario with `[[joints]]`.

use flexjoint_core::chain::closed_loop::ChainLoop;
use flexjoint_core::chain::log::JointsLog;
use flexjoint_core::chain::{aba::aba, crba::crba, rnea};
use flexjoint_core::schema::{joints as schema_joints, robot};
use flexjoint_core::Metrics;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::metrics::{divergence_dict, metrics_dict};
use crate::spec::{guarded, Dict};

/// The joint values `name` as n numbers.
fn joint_values(name: &str, values: &[f64], n: usize) -> PyResult<()> {
    if values.len() != n {
        return Err(PyValueError::new_err(format!("{name}: expected {n} numbers (one per joint), got {}", values.len())));
    }
    Ok(())
}

/// The dynamics of the chain `robot` ({"gravity": [3 floats], "joints": [joint tables]}, as a
/// scenario's `robot.gravity` and `[[joints]]`) at (q, dq): {"M": (n, n), "nle": C dq + g,
/// "g": g, "rnea": M ddq + C dq + g, "aba": the ddq that `tau` gives}.
#[pyfunction]
pub fn chain_dynamics<'py>(
    py: Python<'py>,
    robot: &Bound<'py, PyDict>,
    q: Vec<f64>,
    dq: Vec<f64>,
    ddq: Vec<f64>,
    tau: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        use flexjoint_core::schema::Tree;
        let tree = Dict(robot.clone());
        let error = |e: String| PyValueError::new_err(e);
        let joints = tree.get("joints").ok_or_else(|| PyValueError::new_err("joints: missing; the chain's joint tables, base to tip"))?;
        let tables = robot::joint_tables(joints).map_err(error)?;
        let chain = robot::chain(&tables, robot::gravity_of(tree.get("gravity"), "gravity").map_err(error)?).map_err(error)?;
        let n = chain.n();
        for (name, values) in [("q", &q), ("dq", &dq), ("ddq", &ddq), ("tau", &tau)] {
            joint_values(name, values, n)?;
        }
        let m = crba(&chain, &q);
        let rows: Vec<Vec<f64>> = m[..n].iter().map(|row| row[..n].to_vec()).collect();
        let out = PyDict::new(py);
        out.set_item("M", PyArray2::from_vec2(py, &rows)?)?;
        let vector = |v: [f64; flexjoint_core::chain::MAX_JOINTS]| PyArray1::from_slice(py, &v[..n]);
        out.set_item("nle", vector(rnea::bias(&chain, &q, &dq)))?;
        out.set_item("g", vector(rnea::gravity(&chain, &q)))?;
        out.set_item("rnea", vector(rnea::rnea(&chain, &q, &dq, &ddq)))?;
        out.set_item("aba", vector(aba(&chain, &q, &dq, &tau)))?;
        Ok(out)
    })
}

/// A chain scenario (nested dicts, as its TOML file) read by the core's schema.
fn chain_loop(scenario: &Bound<PyDict>) -> PyResult<ChainLoop> {
    let read = schema_joints::read_chain(&Dict(scenario.clone())).map_err(PyValueError::new_err)?;
    ChainLoop::new(read.chain, &read.transmissions, &read.joints).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Periods of a chain's run between two looks at Python (Ctrl-C, progress): a seven-joint
/// period costs about ten one-link periods.
const PERIODS_PER_CHUNK: usize = 1 << 14;

/// Runs a scenario with `[[joints]]`. Returns a dict: `names` (the log's columns: `t`, then
/// `q[0]`, `dq[0]`, ... per joint), `columns` (name -> numpy array, every `decimate`-th
/// period; empty when `log` is false), `metrics` (one dict per joint), `steps` and
/// `divergence` (None or a dict with joint, t, signal, value). `progress(periods_done,
/// periods_total)`, if given, is called after each chunk; Ctrl-C raises `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (scenario, log = true, decimate = 1, progress = None))]
pub fn simulate_chain<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyDict>,
    log: bool,
    decimate: usize,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let closed_loop = chain_loop(scenario)?;
        let n = closed_loop.n();
        let rows = if log { closed_loop.steps } else { 0 };
        let mut recorder = (Metrics::lanes(closed_loop.window_start, closed_loop.model.ts), JointsLog::new(n, rows, decimate));
        let mut run = closed_loop.start();
        while run.data.periods < closed_loop.steps && run.divergence.is_none() {
            let until = run.data.periods.saturating_add(PERIODS_PER_CHUNK);
            py.allow_threads(|| {
                if log {
                    closed_loop.advance(&mut run, &mut recorder, until)
                } else {
                    closed_loop.advance(&mut run, &mut recorder.0, until)
                }
            });
            py.check_signals()?;
            if let Some(report) = &progress {
                report.call1((run.data.periods, closed_loop.steps))?;
            }
        }
        let (periods, divergence) = (run.data.periods, run.divergence);
        let result = PyDict::new(py);
        let columns = PyDict::new(py);
        let names = recorder.1.names();
        if log {
            for (name, column) in names.iter().zip(recorder.1.into_columns()) {
                columns.set_item(name, PyArray1::from_vec(py, column))?;
            }
        }
        let metrics = PyList::empty(py);
        for joint in 0..n {
            metrics.append(metrics_dict(py, &recorder.0.lane(joint).summary())?)?;
        }
        result.set_item("names", names)?;
        result.set_item("columns", columns)?;
        result.set_item("metrics", metrics)?;
        result.set_item("steps", periods)?;
        let divergence = match divergence {
            None => None,
            Some((joint, d)) => {
                let dict = divergence_dict(py, &d)?;
                dict.set_item("joint", joint)?;
                Some(dict)
            }
        };
        result.set_item("divergence", divergence)?;
        Ok(result)
    })
}

/// Checks a scenario with `[[joints]]` as a run would (the robot, every joint's tables, the
/// composition the joints share) without running it. Returns {"n": joints, "steps": periods,
/// "ts": Ts, "models": each joint's nominal model {"M", "mgl", "K", "D", "B"} as its
/// controller has it}; raises ValueError naming the key (and the joint) otherwise.
#[pyfunction]
pub fn check_chain<'py>(py: Python<'py>, scenario: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let read = schema_joints::read_chain(&Dict(scenario.clone())).map_err(PyValueError::new_err)?;
        let closed_loop = ChainLoop::new(read.chain, &read.transmissions, &read.joints).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let out = PyDict::new(py);
        out.set_item("n", closed_loop.n())?;
        out.set_item("steps", closed_loop.steps)?;
        out.set_item("ts", closed_loop.model.ts)?;
        let models = PyList::empty(py);
        for spec in &read.joints {
            let m = spec.controller.model;
            let model = PyDict::new(py);
            for (name, value) in [("M", m.m), ("mgl", m.mgl), ("K", m.k), ("D", m.d), ("B", m.b)] {
                model.set_item(name, value)?;
            }
            models.append(model)?;
        }
        out.set_item("models", models)?;
        Ok(out)
    })
}
