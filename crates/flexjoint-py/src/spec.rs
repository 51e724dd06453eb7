//! Scenario dict (built by `flexjoint.scenario.Scenario.to_core`) -> core run spec.

use std::panic::{catch_unwind, AssertUnwindSafe};

use flexjoint_core::batch::RunSpec;
use flexjoint_core::friction::Friction;
use flexjoint_core::sensor::SensorParams;
use flexjoint_core::control::{DobInput, DobParams, IsmcParams, LinkPd, MotorLaw, Switching};
use flexjoint_core::{ConfigError, ControllerConfig, FaultPolicy, GuardParams, Disturbances, PlantParams, Signal, SimConfig, Term, TermKind};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub fn config_error(e: ConfigError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Runs `body`, turning a panic into a Python `RuntimeError`.
pub fn guarded<T>(body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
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
            "quintic" => TermKind::Quintic,
            other => return Err(PyValueError::new_err(format!("{field}.kind = {other:?}: allowed values are constant, step, sine, quintic"))),
        };
        parsed.push(Term {
            kind,
            amplitude: item(term, "amplitude", field)?,
            omega: item(term, "omega", field)?,
            phase: item(term, "phase", field)?,
            t0: item(term, "t0", field)?,
            duration: item(term, "duration", field)?,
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
        "super_twisting" => Switching::SuperTwisting { k1: item(&d, "k1", "controller.ismc")?, k2: item(&d, "k2", "controller.ismc")? },
        other => {
            return Err(PyValueError::new_err(format!(
                "controller.ismc.switching = {other:?}: allowed values are sign, sat, super_twisting"
            )))
        }
    };
    Ok(Some(IsmcParams { d_max: item(&d, "d_max", "controller.ismc")?, switching }))
}

/// Everything one run needs, converted from the scenario dict.
pub fn spec(dict: &Bound<PyDict>) -> PyResult<RunSpec> {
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
        tau_max: item(&c, "tau_max", "actuator")?,
        reference_rate: item(&c, "reference_rate", "actuator")?,
    };
    let disturbances = Disturbances {
        tau_f: signal(item(dict, "tau_f", "scenario")?, "disturbance.tau_f")?,
        tau_ext: signal(item(dict, "tau_ext", "scenario")?, "disturbance.tau_ext")?,
    };
    let (sensor, friction) = realism(dict)?;
    Ok(RunSpec { plant, controller, sim, disturbances, window_start: item(&s, "window_start", "sim")?, sensor, friction })
}

/// The sensor model and motor friction of a scenario (T-eqs. 40-43); ideal and none when the
/// scenario has neither.
pub fn realism(dict: &Bound<PyDict>) -> PyResult<(SensorParams, Option<Friction>)> {
    let sensor = match table(dict, "sensor", "scenario")? {
        None => SensorParams::IDEAL,
        Some(t) => SensorParams {
            noise_std: item(&t, "noise_std", "sensor")?,
            counts_per_rev: item(&t, "counts_per_rev", "sensor")?,
            delay: item(&t, "delay", "sensor")?,
            seed: item(&t, "seed", "sensor")?,
        },
    };
    let friction = match table(dict, "friction", "scenario")? {
        None => None,
        Some(t) => Some(
            Friction::new(item(&t, "viscous", "friction")?, item(&t, "coulomb", "friction")?, item(&t, "speed", "friction")?)
                .map_err(config_error)?,
        ),
    };
    Ok((sensor, friction))
}

/// The checks and limits of the fault-safe per-step controller: the scenario's `safety` table
/// (validated by `flexjoint.scenario`), with the output limit `actuator.tau_max`.
pub fn guard_params(dict: &Bound<PyDict>) -> PyResult<GuardParams> {
    let s = required_table(dict, "safety", "scenario")?;
    let c = required_table(dict, "controller", "scenario")?;
    let policy: String = item(&s, "policy", "safety")?;
    let policy = match policy.as_str() {
        "hold" => FaultPolicy::Hold,
        "zero" => FaultPolicy::Zero,
        "ramp" => FaultPolicy::Ramp,
        other => return Err(PyValueError::new_err(format!("safety.policy = {other:?}: allowed values are hold, zero, ramp"))),
    };
    let max: Vec<f64> = item(&s, "max_abs_state", "safety")?;
    let max_abs_state: [f64; 4] =
        max.try_into().map_err(|_| PyValueError::new_err("safety.max_abs_state: expected 4 values (q, dq, th, dth)"))?;
    Ok(GuardParams {
        policy,
        max_abs_state,
        time_tolerance: item(&s, "time_tolerance", "safety")?,
        tau_max: item(&c, "tau_max", "actuator")?,
        tau_rate_max: item(&s, "tau_rate_max", "safety")?,
    })
}
