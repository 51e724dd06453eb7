//! A scenario from Python -> the core's typed specification. Python hands over the scenario as
//! nested dicts, the shape of its TOML file (`Scenario.to_toml_dict`); the one reader of the
//! core (`flexjoint_core::schema::read`) checks it and builds the `ScenarioSpec`, as the C ABI
//! does for a TOML table. Also the schema itself, for `flexjoint.scenario` to build its key
//! reference from.

use std::panic::{catch_unwind, AssertUnwindSafe};

use flexjoint_core::batch::RunSpec;
use flexjoint_core::friction::Friction;
use flexjoint_core::schema::{self as core_schema, Default, Kind, Node, ScenarioSpec, Tree, Value};
use flexjoint_core::sensor::SensorParams;
use flexjoint_core::{ConfigError, GuardParams};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyList, PyString};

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

/// A table of the scenario: a dict.
#[derive(Clone)]
pub struct Dict<'py>(pub Bound<'py, PyDict>);

/// `type(value).__name__ repr(value)`, as Python's messages write a value.
fn describe(value: &Bound<PyAny>) -> String {
    let name = value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "object".into());
    let repr = value.repr().map(|r| r.to_string()).unwrap_or_default();
    format!("{name} {repr}")
}

/// A Python value as the reader sees it: bools are never numbers, numpy numbers are numbers.
fn node<'py>(value: &Bound<'py, PyAny>) -> Node<Dict<'py>> {
    let what = describe(value);
    let numbers = value.py().import("numbers").ok();
    let is = |class: &str| numbers.as_ref().and_then(|m| m.getattr(class).ok()).is_some_and(|c| value.is_instance(&c).unwrap_or(false));
    let value = if value.is_instance_of::<PyBool>() {
        Value::Bool(value.extract().unwrap_or(false))
    } else if let Ok(s) = value.downcast::<PyString>() {
        Value::Str(s.to_string())
    } else if let Ok(d) = value.downcast::<PyDict>() {
        Value::Table(Dict(d.clone()))
    } else if let Ok(list) = value.downcast::<PyList>() {
        Value::List(list.iter().map(|item| node(&item)).collect())
    } else if value.is_instance_of::<PyInt>() || is("Integral") {
        match value.extract::<i64>() {
            Ok(i) => Value::Int(i),
            Err(_) => Value::Huge(value.str().map(|s| s.to_string()).unwrap_or_default()),
        }
    } else if is("Real") {
        value.extract::<f64>().map(Value::Float).unwrap_or(Value::Other)
    } else {
        Value::Other
    };
    Node { value, what }
}

impl<'py> Tree for Dict<'py> {
    fn keys(&self) -> Vec<String> {
        self.0.keys().iter().map(|k| k.str().map(|s| s.to_string()).unwrap_or_default()).collect()
    }
    fn get(&self, key: &str) -> Option<Node<Self>> {
        self.0.get_item(key).ok().flatten().map(|v| node(&v))
    }
}

/// The scenario checked and typed; a refused value is a `ValueError` naming the key.
pub fn scenario_spec(dict: &Bound<PyDict>) -> PyResult<ScenarioSpec> {
    core_schema::read(Dict(dict.clone())).map_err(PyValueError::new_err)
}

/// Everything one run needs.
pub fn spec(dict: &Bound<PyDict>) -> PyResult<RunSpec> {
    Ok(scenario_spec(dict)?.run_spec())
}

/// The sensor model and motor friction of a scenario (T-eqs. 40-43).
pub fn realism(dict: &Bound<PyDict>) -> PyResult<(SensorParams, Option<Friction>)> {
    let run = spec(dict)?;
    Ok((run.sensor, run.friction))
}

/// The checks and limits of the fault-safe per-step controller.
pub fn guard_params(dict: &Bound<PyDict>) -> PyResult<GuardParams> {
    Ok(scenario_spec(dict)?.guard_params())
}

/// Checks a scenario (nested dicts, as its TOML file) with the core's reader: every key's
/// type and rule, and the checks between keys. Raises ValueError naming the key.
#[pyfunction]
pub fn check_scenario(scenario: &Bound<PyDict>) -> PyResult<()> {
    guarded(|| scenario_spec(scenario).map(|_| ()))
}

/// The typed specification of one run of `scenario`, as text (Rust's `Debug` of `RunSpec`):
/// two scenarios give the same text exactly when they give the same run.
#[pyfunction]
pub fn describe_run(scenario: &Bound<PyDict>) -> PyResult<String> {
    guarded(|| Ok(format!("{:?}", spec(scenario)?)))
}

/// The kind ("float" or "int") of a number of `scenario` that the runs of a batch may vary
/// (`plant.K`, `disturbance.tau_f[0].amplitude`); ValueError saying why not otherwise.
#[pyfunction]
pub fn number_kind(scenario: &Bound<PyDict>, path: &str) -> PyResult<&'static str> {
    guarded(|| {
        let spec = scenario_spec(scenario)?;
        let address = core_schema::Address::parse(path).map_err(PyValueError::new_err)?;
        if let Some(reason) = address.unused(&spec) {
            return Err(PyValueError::new_err(reason));
        }
        Ok(if address.is_int() { "int" } else { "float" })
    })
}

fn default_object(py: Python, default: Default) -> PyObject {
    match default {
        Default::None | Default::Required => py.None(),
        Default::Float(x) | Default::Signal(x) => x.into_pyobject(py).map(|o| o.into_any().unbind()).unwrap_or_else(|_| py.None()),
        Default::Int(i) => i.into_pyobject(py).map(|o| o.into_any().unbind()).unwrap_or_else(|_| py.None()),
        Default::Bool(b) => PyBool::new(py, b).to_owned().into_any().unbind(),
        Default::Str(s) => PyString::new(py, s).into_any().unbind(),
        Default::Empty => PyList::empty(py).into_any().unbind(),
    }
}

/// The scenario schema: `keys` (path, kind, default, allowed, choices, doc, required,
/// front_end, overridable), `terms` (the keys of a signal term), `law_keys`, `presets`,
/// `grid_keys`.
#[pyfunction]
pub fn schema<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let keys = PyList::empty(py);
    for key in core_schema::KEYS.iter() {
        let d = PyDict::new(py);
        d.set_item("path", key.path)?;
        d.set_item("kind", key.kind.name())?;
        d.set_item("default", default_object(py, key.default))?;
        d.set_item("allowed", if key.rule == core_schema::Rule::Any { String::new() } else { key.rule.allowed() })?;
        d.set_item("choices", choices(&key.rule))?;
        d.set_item("doc", key.doc)?;
        d.set_item("front_end", matches!(key.set, core_schema::Set::FrontEnd))?;
        d.set_item("overridable", key.overridable())?;
        keys.append(d)?;
    }
    let terms = PyList::empty(py);
    for key in core_schema::TERM_KEYS {
        let d = PyDict::new(py);
        d.set_item("name", key.name)?;
        d.set_item("kind", if key.field.is_some() { Kind::Float.name() } else { Kind::Str.name() })?;
        d.set_item("default", default_object(py, key.default))?;
        d.set_item("required", key.default == Default::Required)?;
        d.set_item("allowed", key.rule.allowed())?;
        d.set_item("choices", choices(&key.rule))?;
        d.set_item("doc", key.doc)?;
        terms.append(d)?;
    }
    let laws = PyDict::new(py);
    for (law, gains) in core_schema::LAW_KEYS {
        laws.set_item(law, gains.to_vec())?;
    }
    let presets = PyDict::new(py);
    for (name, p) in core_schema::PRESETS {
        presets.set_item(name, plant_dict(py, p)?)?;
    }
    let out = PyDict::new(py);
    out.set_item("keys", keys)?;
    out.set_item("terms", terms)?;
    out.set_item("law_keys", laws)?;
    out.set_item("presets", presets)?;
    out.set_item("grid_keys", core_schema::GRID_KEYS.to_vec())?;
    Ok(out)
}

fn choices(rule: &core_schema::Rule) -> Vec<&'static str> {
    match rule {
        core_schema::Rule::Choice(names) => names.to_vec(),
        _ => Vec::new(),
    }
}

/// Plant parameters by their key names (`M`, `mgl`, ...).
fn plant_dict<'py>(py: Python<'py>, p: &flexjoint_core::PlantParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for param in core_schema::PLANT_PARAMS {
        d.set_item(param.name, (param.get)(p))?;
    }
    Ok(d)
}

/// The typed specification of one run as plain Python values, for the Python code that needs
/// what a run integrates (plant backends, the linear analysis): `plant` (the physical plant),
/// `model`, `sensor` (None when ideal), `friction` (None when none), `sim`, `tau_max`.
#[pyfunction]
pub fn run_parts<'py>(py: Python<'py>, scenario: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    guarded(|| {
        let run = spec(scenario)?;
        let d = PyDict::new(py);
        d.set_item("plant", plant_dict(py, &run.plant)?)?;
        d.set_item("model", plant_dict(py, &run.controller.model)?)?;
        if run.sensor == SensorParams::IDEAL {
            d.set_item("sensor", py.None())?;
        } else {
            let s = PyDict::new(py);
            s.set_item("noise_std", run.sensor.noise_std.to_vec())?;
            s.set_item("counts_per_rev", run.sensor.counts_per_rev)?;
            s.set_item("delay", run.sensor.delay)?;
            s.set_item("seed", run.sensor.seed)?;
            d.set_item("sensor", s)?;
        }
        match run.friction {
            None => d.set_item("friction", py.None())?,
            Some(f) => {
                let t = PyDict::new(py);
                for (k, v) in [("viscous", f.viscous), ("coulomb", f.coulomb), ("speed", f.speed)] {
                    t.set_item(k, v)?;
                }
                d.set_item("friction", t)?;
            }
        }
        let sim = PyDict::new(py);
        sim.set_item("Ts", run.sim.ts)?;
        sim.set_item("substeps", run.sim.substeps)?;
        sim.set_item("steps", run.sim.steps)?;
        sim.set_item("x0", run.sim.x0.to_vec())?;
        sim.set_item("max_abs", run.sim.max_abs)?;
        sim.set_item("window_start", run.window_start)?;
        d.set_item("sim", sim)?;
        d.set_item("tau_max", run.controller.tau_max)?;
        Ok(d)
    })
}
