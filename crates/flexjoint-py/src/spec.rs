//! Scenario dict (built by `flexjoint.scenario.Scenario.to_core`) -> core run spec.

use std::panic::{catch_unwind, AssertUnwindSafe};

use flexjoint_core::batch::RunSpec;
use flexjoint_core::friction::Friction;
use flexjoint_core::sensor::SensorParams;
use flexjoint_core::spec::{self, KeyValues};
use flexjoint_core::{ConfigError, Disturbances, GuardParams, SimConfig};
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

/// A scenario dict as the core's key-value view: the one reader of the controller's keys
/// (`flexjoint_core::spec`) reads it as the C ABI reads a TOML table.
#[derive(Clone)]
pub struct Dict<'py>(pub Bound<'py, PyDict>);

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

impl<'py> KeyValues for Dict<'py> {
    type Error = PyErr;
    fn error(message: String) -> PyErr {
        PyValueError::new_err(message)
    }
    fn number(&self, key: &str, path: &str) -> PyResult<f64> {
        item(&self.0, key, path)
    }
    fn optional_number(&self, key: &str, path: &str) -> PyResult<Option<f64>> {
        item(&self.0, key, path)
    }
    fn count(&self, key: &str, path: &str) -> PyResult<usize> {
        item(&self.0, key, path)
    }
    fn flag(&self, key: &str, path: &str) -> PyResult<bool> {
        item(&self.0, key, path)
    }
    fn text(&self, key: &str, path: &str) -> PyResult<String> {
        item(&self.0, key, path)
    }
    fn numbers(&self, key: &str, path: &str) -> PyResult<Vec<f64>> {
        item(&self.0, key, path)
    }
    fn table(&self, key: &str, path: &str) -> PyResult<Option<Self>> {
        Ok(table(&self.0, key, path)?.map(Dict))
    }
    fn tables(&self, key: &str, path: &str) -> PyResult<Vec<Self>> {
        let list: Vec<Bound<'py, PyDict>> = item(&self.0, key, path)?;
        Ok(list.into_iter().map(Dict).collect())
    }
}

fn required_table<'py>(dict: &Bound<'py, PyDict>, key: &str, path: &str) -> PyResult<Bound<'py, PyDict>> {
    table(dict, key, path)?.ok_or_else(|| PyValueError::new_err(format!("{path}.{key}: missing")))
}

/// Everything one run needs, converted from the scenario dict.
pub fn spec(dict: &Bound<PyDict>) -> PyResult<RunSpec> {
    let root = Dict(dict.clone());
    let plant = spec::plant_params(&Dict(required_table(dict, "plant", "scenario")?), "plant")?
        .validated(flexjoint_core::plant::Prefix::Plant)
        .map_err(config_error)?;
    let controller = spec::controller_config(&root)?;
    let s = required_table(dict, "sim", "scenario")?;
    let ts = controller.ts;
    let x0: Vec<f64> = item(&s, "x0", "sim")?;
    let x0: [f64; 4] = x0.try_into().map_err(|_| PyValueError::new_err("sim.x0: expected 4 values (q, dq, th, dth)"))?;
    let sim = SimConfig { ts, substeps: item(&s, "substeps", "sim")?, steps: item(&s, "steps", "sim")?, x0, max_abs: item(&s, "max_abs", "sim")? }
        .validated()
        .map_err(config_error)?;
    let disturbances = Disturbances {
        tau_f: spec::signal(&root.tables("tau_f", "scenario")?, "disturbance.tau_f")?,
        tau_ext: spec::signal(&root.tables("tau_ext", "scenario")?, "disturbance.tau_ext")?,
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
    spec::guard_params(&Dict(dict.clone()))
}
