//! Thin PyO3 bindings of flexjoint-core: a validated scenario (a dict built by
//! `flexjoint.scenario`) goes in, numpy arrays and plain dicts come out. The simulation runs
//! with the GIL released; a Rust panic is caught and raised as `RuntimeError`, never a crash.

use std::panic::{catch_unwind, AssertUnwindSafe};

use flexjoint_core::control::{DobInput, DobParams, IsmcParams, LinkPd, MotorLaw, Switching};
use flexjoint_core::sim::TrajectoryLog;
use flexjoint_core::{
    run, ConfigError, ControlOutput, Controller, ControllerConfig, Disturbances, Metrics, MetricsSummary,
    PlantParams, Signal, SimConfig, Term, TermKind,
};
use numpy::IntoPyArray;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Everything one run needs, converted from the scenario dict.
struct Spec {
    plant: PlantParams,
    controller: ControllerConfig,
    sim: SimConfig,
    disturbances: Disturbances,
    window_start: f64,
}

fn config_error(e: ConfigError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Runs `body`, turning a panic into a Python `RuntimeError`.
fn guarded<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(result) => result,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Err(PyRuntimeError::new_err(format!("flexjoint internal error (please report): {what}")))
        }
    }
}

fn item<'py, T: FromPyObject<'py>>(dict: &Bound<'py, PyDict>, key: &str, path: &str) -> PyResult<T> {
    let value = dict
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("{path}.{key}: missing")))?;
    value
        .extract()
        .map_err(|e| PyValueError::new_err(format!("{path}.{key}: {e}")))
}

fn table<'py>(dict: &Bound<'py, PyDict>, key: &str, path: &str) -> PyResult<Option<Bound<'py, PyDict>>> {
    match dict.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => Ok(Some(v.downcast_into::<PyDict>().map_err(|_| PyValueError::new_err(format!("{path}.{key}: expected a table")))?)),
    }
}

fn required_table<'py>(dict: &Bound<'py, PyDict>, key: &str, path: &str) -> PyResult<Bound<'py, PyDict>> {
    table(dict, key, path)?.ok_or_else(|| PyValueError::new_err(format!("{path}.{key}: missing")))
}

fn plant_params(dict: &Bound<PyDict>, path: &str) -> PyResult<PlantParams> {
    Ok(PlantParams {
        m: item(dict, "M", path)?,
        mgl: item(dict, "mgl", path)?,
        k: item(dict, "K", path)?,
        d: item(dict, "D", path)?,
        b: item(dict, "B", path)?,
    })
}

fn signal(terms: Vec<Bound<PyDict>>, field: &'static str) -> PyResult<Signal> {
    let mut parsed = Vec::with_capacity(terms.len());
    for term in &terms {
        let kind: String = item(term, "kind", field)?;
        let kind = match kind.as_str() {
            "constant" => TermKind::Constant,
            "step" => TermKind::Step,
            "sine" => TermKind::Sine,
            other => return Err(PyValueError::new_err(format!("{field}.kind = {other:?}: allowed values are constant, step, sine"))),
        };
        parsed.push(Term {
            kind,
            amplitude: item(term, "amplitude", field)?,
            omega: item(term, "omega", field)?,
            phase: item(term, "phase", field)?,
            t0: item(term, "t0", field)?,
        });
    }
    Signal::new(field, &parsed).map_err(config_error)
}

fn motor_law(c: &Bound<PyDict>) -> PyResult<MotorLaw> {
    let law: String = item(c, "law", "controller")?;
    let gains = required_table(c, "gains", "controller")?;
    let path = "controller.idapbc";
    match law.as_str() {
        "paper" => Ok(MotorLaw::Paper { kp_prime: item(&gains, "Kp_prime", path)?, kd: item(&gains, "Kd", path)?, kf: item(&gains, "Kf", path)? }),
        "matched" => Ok(MotorLaw::Matched { kp: item(&gains, "Kp", path)?, r4: item(&gains, "r4", path)?, r5: item(&gains, "r5", path)? }),
        other => Err(PyValueError::new_err(format!("controller.idapbc.law = {other:?}: allowed values are paper, matched"))),
    }
}

fn dob_params(c: &Bound<PyDict>) -> PyResult<Option<DobParams>> {
    let Some(d) = table(c, "dob", "controller")? else { return Ok(None) };
    let input: String = item(&d, "input", "controller.dob")?;
    let input = match input.as_str() {
        "command" => DobInput::Command,
        "measured" => DobInput::Measured,
        other => return Err(PyValueError::new_err(format!("controller.dob.input = {other:?}: allowed values are command, measured"))),
    };
    Ok(Some(DobParams { order: item(&d, "order", "controller.dob")?, cutoff: item(&d, "cutoff", "controller.dob")?, input }))
}

fn ismc_params(c: &Bound<PyDict>) -> PyResult<Option<IsmcParams>> {
    let Some(d) = table(c, "ismc", "controller")? else { return Ok(None) };
    let switching: String = item(&d, "switching", "controller.ismc")?;
    let switching = match switching.as_str() {
        "sign" => Switching::Sign,
        "sat" => Switching::Sat { phi: item(&d, "phi", "controller.ismc")? },
        other => return Err(PyValueError::new_err(format!("controller.ismc.switching = {other:?}: allowed values are sign, sat"))),
    };
    Ok(Some(IsmcParams { d_max: item(&d, "d_max", "controller.ismc")?, switching }))
}

fn spec(dict: &Bound<PyDict>) -> PyResult<Spec> {
    let plant = plant_params(&required_table(dict, "plant", "scenario")?, "plant")?
        .validated(flexjoint_core::plant::Prefix::Plant)
        .map_err(config_error)?;
    let model = plant_params(&required_table(dict, "model", "scenario")?, "model")?;
    let s = required_table(dict, "sim", "scenario")?;
    let c = required_table(dict, "controller", "scenario")?;
    let ts: f64 = item(&s, "Ts", "sim")?;
    let x0: Vec<f64> = item(&s, "x0", "sim")?;
    let x0: [f64; 4] = x0.try_into().map_err(|_| PyValueError::new_err("sim.x0: expected 4 values (q, dq, th, dth)"))?;
    let sim = SimConfig { ts, substeps: item(&s, "substeps", "sim")?, steps: item(&s, "steps", "sim")?, x0, max_abs: item(&s, "max_abs", "sim")? }
        .validated()
        .map_err(config_error)?;
    let controller = ControllerConfig {
        ts,
        model,
        b0: item(&c, "B0", "controller")?,
        reference: signal(item(dict, "reference", "scenario")?, "reference.q_d")?,
        link: LinkPd { kp: item(&c, "kp", "controller.link")?, kd: item(&c, "kd", "controller.link")? },
        dob: dob_params(&c)?,
        gravity_ff: item(&c, "gravity_ff", "controller")?,
        motor: motor_law(&c)?,
        ismc: ismc_params(&c)?,
    };
    let disturbances = Disturbances {
        tau_f: signal(item(dict, "tau_f", "scenario")?, "disturbance.tau_f")?,
        tau_ext: signal(item(dict, "tau_ext", "scenario")?, "disturbance.tau_ext")?,
    };
    Ok(Spec { plant, controller, sim, disturbances, window_start: item(&s, "window_start", "sim")? })
}

fn output_dict<'py>(py: Python<'py>, o: &ControlOutput) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in [("q_d", o.q_d), ("th_d", o.th_d), ("tau", o.tau), ("u0", o.u0), ("u_d", o.u_d), ("tau_m", o.tau_m), ("sigma", o.sigma), ("dhat", o.dhat)] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

fn metrics_dict<'py>(py: Python<'py>, m: &MetricsSummary) -> PyResult<Bound<'py, PyDict>> {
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
        let mut controller = Controller::new(&spec.controller).map_err(config_error)?;
        let rows = if log { spec.sim.steps } else { 0 };
        let mut recorder = (Metrics::new(spec.window_start, spec.sim.ts), TrajectoryLog::new(rows, decimate));
        let outcome = py.allow_threads(|| {
            if log {
                run(&spec.plant, &mut controller, &spec.sim, &spec.disturbances, &mut recorder)
            } else {
                run(&spec.plant, &mut controller, &spec.sim, &spec.disturbances, &mut recorder.0)
            }
        });
        let result = PyDict::new(py);
        let columns = PyDict::new(py);
        if log {
            for (name, column) in TrajectoryLog::NAMES.iter().zip(recorder.1.columns) {
                columns.set_item(name, column.into_pyarray(py))?;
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
    Ok(())
}
