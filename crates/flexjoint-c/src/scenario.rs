//! A scenario TOML file -> the controller's [`ControllerConfig`].
//!
//! The file is read in the form the scenario files have (`scenarios/paper/*.toml`), turned into
//! the flat tables that `flexjoint.scenario.Scenario.to_core` produces ([`core_tables`]), and
//! those are read by the one reader of the controller's keys, `flexjoint_core::spec`, which the
//! Python bindings use on the dict `to_core` returns. Defaults are not filled in here: every key
//! the controller reads must be in the file (as `Scenario.to_toml_dict` writes it), except the
//! signal terms' `omega`, `phase`, `t0` and `duration` (0 when left out, as in Python), the
//! model's keys (the plant's when left out, then the `paper` preset's) and `actuator.tau_max`
//! (no limit when left out), and the `[safety]` table (the defaults when the whole table is left
//! out; every key but `tau_rate_max` when it is there). A key the scenario schema does not know, in a table the controller
//! reads, is an error.

use flexjoint_core::spec::{self, KeyValues};
use flexjoint_core::{ControllerConfig, GuardParams, PlantParams};
use toml::{Table, Value};

/// A TOML table as the core's key-value view.
#[derive(Clone, Copy)]
pub struct TomlView<'a>(pub &'a Table);

fn type_name(v: &Value) -> &'static str {
    v.type_str()
}

impl<'a> TomlView<'a> {
    fn get(&self, key: &str, path: &str) -> Result<&'a Value, String> {
        self.0.get(key).ok_or_else(|| format!("{path}.{key}: missing"))
    }
}

impl<'a> KeyValues for TomlView<'a> {
    type Error = String;
    fn error(message: String) -> String {
        message
    }
    fn number(&self, key: &str, path: &str) -> Result<f64, String> {
        match self.get(key, path)? {
            Value::Float(x) => Ok(*x),
            Value::Integer(i) => Ok(*i as f64),
            v => Err(format!("{path}.{key}: expected a number, got {}", type_name(v))),
        }
    }
    fn optional_number(&self, key: &str, path: &str) -> Result<Option<f64>, String> {
        if self.0.contains_key(key) { self.number(key, path).map(Some) } else { Ok(None) }
    }
    fn count(&self, key: &str, path: &str) -> Result<usize, String> {
        match self.get(key, path)? {
            Value::Integer(i) if *i >= 0 => Ok(*i as usize),
            Value::Integer(i) => Err(format!("{path}.{key} = {i}: expected an integer >= 0")),
            Value::Float(x) => Err(format!("{path}.{key} = {x}: expected an integer >= 0")),
            v => Err(format!("{path}.{key}: expected an integer >= 0, got {}", type_name(v))),
        }
    }
    fn flag(&self, key: &str, path: &str) -> Result<bool, String> {
        match self.get(key, path)? {
            Value::Boolean(b) => Ok(*b),
            v => Err(format!("{path}.{key}: expected true or false, got {}", type_name(v))),
        }
    }
    fn text(&self, key: &str, path: &str) -> Result<String, String> {
        match self.get(key, path)? {
            Value::String(s) => Ok(s.clone()),
            v => Err(format!("{path}.{key}: expected a string, got {}", type_name(v))),
        }
    }
    fn numbers(&self, key: &str, path: &str) -> Result<Vec<f64>, String> {
        match self.get(key, path)? {
            Value::Array(items) => items
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::Float(x) => Ok(*x),
                    Value::Integer(n) => Ok(*n as f64),
                    v => Err(format!("{path}.{key}[{i}]: expected a number, got {}", type_name(v))),
                })
                .collect(),
            v => Err(format!("{path}.{key}: expected a list of numbers, got {}", type_name(v))),
        }
    }
    fn table(&self, key: &str, path: &str) -> Result<Option<Self>, String> {
        match self.0.get(key) {
            None => Ok(None),
            Some(Value::Table(t)) => Ok(Some(TomlView(t))),
            Some(_) => Err(format!("{path}.{key}: expected a table")),
        }
    }
    fn tables(&self, key: &str, path: &str) -> Result<Vec<Self>, String> {
        match self.get(key, path)? {
            Value::Array(items) => items
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::Table(t) => Ok(TomlView(t)),
                    _ => Err(format!("{path}.{key}[{i}]: expected a table")),
                })
                .collect(),
            v => Err(format!("{path}.{key}: expected a list of tables, got {}", type_name(v))),
        }
    }
}

/// The keys of the scenario schema (`flexjoint.scenario.SCHEMA`), per table.
const SCHEMA: &[(&str, &[&str])] = &[
    ("", &["name", "description"]),
    ("plant", &["preset", "M", "mgl", "K", "D", "B"]),
    ("model", &["M", "mgl", "K", "D", "B"]),
    ("sim", &["Ts", "substeps", "T", "decimate", "max_abs", "metrics_from", "backend"]),
    ("initial", &["q", "dq", "th", "dth"]),
    ("reference", &["q_d"]),
    ("disturbance", &["tau_f", "tau_ext"]),
    ("mismatch", &["M", "mgl", "K", "D", "B"]),
    ("sensor", &["noise_q", "noise_dq", "noise_th", "noise_dth", "counts_per_rev", "delay", "seed"]),
    ("friction", &["viscous", "coulomb", "speed"]),
    ("actuator", &["tau_max", "reference_rate"]),
    ("safety", &["policy", "max_q", "max_dq", "max_th", "max_dth", "time_tolerance", "tau_rate_max"]),
    ("montecarlo", &["vary", "error_bound", "worst"]),
    ("controller", &["B0", "gravity_ff", "link", "dob", "idapbc", "ismc"]),
    ("controller.link", &["kp", "kd"]),
    ("controller.dob", &["enabled", "order", "cutoff", "input"]),
    ("controller.idapbc", &["law", "Kp_prime", "Kd", "Kf", "Kp", "r4", "r5"]),
    ("controller.ismc", &["enabled", "d_max", "switching", "phi", "k1", "k2"]),
];

const TABLES: &[&str] =
    &["plant", "model", "sim", "initial", "reference", "disturbance", "mismatch", "sensor", "friction", "actuator", "safety", "montecarlo", "controller"];

const TERM_KEYS: &[&str] = &["kind", "amplitude", "omega", "phase", "t0", "duration"];

fn allowed(table: &str) -> &'static [&'static str] {
    SCHEMA.iter().find(|(name, _)| *name == table).map(|(_, keys)| *keys).unwrap_or(&[])
}

/// Checks that every key of `table` (at dotted `path`) is in the schema.
fn known_keys(table: &Table, path: &str, keys: &[&str]) -> Result<(), String> {
    for key in table.keys() {
        if !keys.contains(&key.as_str()) {
            let at = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
            return Err(format!("{at}: unknown key; allowed keys here: {}", keys.join(", ")));
        }
    }
    Ok(())
}

fn sub<'a>(root: &'a Table, key: &str, path: &str) -> Result<Option<&'a Table>, String> {
    match root.get(key) {
        None => Ok(None),
        Some(Value::Table(t)) => Ok(Some(t)),
        Some(_) => Err(format!("{}: expected a table", if path.is_empty() { key.to_string() } else { format!("{path}.{key}") })),
    }
}

fn required<'a>(table: &'a Table, key: &str, path: &str) -> Result<&'a Value, String> {
    table.get(key).ok_or_else(|| format!("{path}.{key}: missing (the C ABI reads complete scenarios: Scenario.to_toml_dict)"))
}

/// Copies `keys` of `from` that are present into `to`.
fn copy(from: &Table, to: &mut Table, keys: &[&str]) {
    for key in keys {
        if let Some(v) = from.get(*key) {
            to.insert((*key).to_string(), v.clone());
        }
    }
}

/// A signal as a list of complete term tables: a number is a step at t = 0 (`kind` names what a
/// number means); a term's omega, phase, t0 and duration are 0 when left out.
fn terms(value: &Value, path: &str, kind: &str) -> Result<Value, String> {
    let full = |kind: &str, amplitude: Value| {
        let mut t = Table::new();
        t.insert("kind".into(), Value::String(kind.into()));
        t.insert("amplitude".into(), amplitude);
        for key in &TERM_KEYS[2..] {
            t.insert((*key).into(), Value::Float(0.0));
        }
        t
    };
    match value {
        Value::Float(_) | Value::Integer(_) => Ok(Value::Array(vec![Value::Table(full(kind, value.clone()))])),
        Value::Array(items) => {
            let mut out = Vec::with_capacity(items.len());
            for (i, item) in items.iter().enumerate() {
                let where_ = format!("{path}[{i}]");
                let Value::Table(term) = item else {
                    return Err(format!("{where_}: expected a table like {{kind = \"sine\", amplitude = 1, omega = 5}}"));
                };
                known_keys(term, &where_, TERM_KEYS)?;
                let kind = match term.get("kind") {
                    Some(Value::String(k)) => k.clone(),
                    Some(_) => return Err(format!("{where_}.kind: expected a string")),
                    None => return Err(format!("{where_}.kind: missing")),
                };
                if kind == "sine" && !term.contains_key("omega") {
                    return Err(format!("{where_}.omega: missing (a sine needs its angular frequency [rad/s])"));
                }
                let mut t = full(&kind, required(term, "amplitude", &where_)?.clone());
                copy(term, &mut t, &TERM_KEYS[2..]);
                out.push(Value::Table(t));
            }
            Ok(Value::Array(out))
        }
        _ => Err(format!("{path}: expected a number or a list of terms")),
    }
}

fn enabled(table: &Table, path: &str) -> Result<bool, String> {
    match required(table, "enabled", path)? {
        Value::Boolean(b) => Ok(*b),
        _ => Err(format!("{path}.enabled: expected true or false")),
    }
}

/// The flat tables `Scenario.to_core` produces, as far as the controller reads them: `sim.Ts`,
/// `model`, `controller`, `reference`.
pub fn core_tables(file: &Table) -> Result<Table, String> {
    known_keys(file, "", &[allowed(""), TABLES].concat())?;
    let empty = Table::new();
    let table = |key: &str| -> Result<&Table, String> {
        let t = sub(file, key, "")?.unwrap_or(&empty);
        known_keys(t, key, allowed(key))?;
        Ok(t)
    };
    let (plant, model, sim, actuator, reference) = (table("plant")?, table("model")?, table("sim")?, table("actuator")?, table("reference")?);
    let safety = table("safety")?;
    let c = table("controller")?;
    let part = |key: &str| -> Result<&Table, String> {
        let path = format!("controller.{key}");
        let t = sub(c, key, "controller")?.unwrap_or(&empty);
        known_keys(t, &path, allowed(&path))?;
        Ok(t)
    };
    let (link, dob, idapbc, ismc) = (part("link")?, part("dob")?, part("idapbc")?, part("ismc")?);

    let mut core = Table::new();
    let mut core_sim = Table::new();
    core_sim.insert("Ts".into(), required(sim, "Ts", "sim")?.clone());
    core.insert("sim".into(), Value::Table(core_sim));

    // The controller's model: model.* where set, else plant.*, else the preset's value.
    let preset = match plant.get("preset") {
        None => "paper",
        Some(Value::String(p)) => p.as_str(),
        Some(_) => return Err("plant.preset: expected a string".into()),
    };
    if preset != "paper" {
        return Err(format!("plant.preset = {preset:?}: allowed values are paper"));
    }
    let p = PlantParams::PAPER;
    let mut core_model = Table::new();
    for (key, preset_value) in [("M", p.m), ("mgl", p.mgl), ("K", p.k), ("D", p.d), ("B", p.b)] {
        let v = model.get(key).or_else(|| plant.get(key)).cloned().unwrap_or(Value::Float(preset_value));
        core_model.insert(key.into(), v);
    }
    core.insert("model".into(), Value::Table(core_model));

    let mut cc = Table::new();
    copy(c, &mut cc, &["B0", "gravity_ff"]);
    copy(link, &mut cc, &["kp", "kd"]);
    if enabled(dob, "controller.dob")? {
        let mut d = Table::new();
        copy(dob, &mut d, &["order", "cutoff", "input"]);
        cc.insert("dob".into(), Value::Table(d));
    }
    let law = required(idapbc, "law", "controller.idapbc")?.clone();
    let gains_of: &[&str] = match law.as_str() {
        Some("paper") => &["Kp_prime", "Kd", "Kf"],
        Some("matched") => &["Kp", "r4", "r5"],
        _ => &[],
    };
    let mut gains = Table::new();
    copy(idapbc, &mut gains, gains_of);
    cc.insert("law".into(), law);
    cc.insert("gains".into(), Value::Table(gains));
    if enabled(ismc, "controller.ismc")? {
        let mut m = Table::new();
        copy(ismc, &mut m, &["d_max", "switching", "phi", "k1", "k2"]);
        cc.insert("ismc".into(), Value::Table(m));
    }
    copy(actuator, &mut cc, &["tau_max", "reference_rate"]);
    core.insert("controller".into(), Value::Table(cc));
    // The fault-safe step's checks: the table as given, every key set; the defaults of
    // flexjoint.scenario (GuardParams::DEFAULT) when the file has no [safety] table.
    let mut core_safety = Table::new();
    if file.contains_key("safety") {
        let mut max = Vec::with_capacity(4);
        for key in ["max_q", "max_dq", "max_th", "max_dth"] {
            max.push(required(safety, key, "safety")?.clone());
        }
        core_safety.insert("policy".into(), required(safety, "policy", "safety")?.clone());
        core_safety.insert("max_abs_state".into(), Value::Array(max));
        core_safety.insert("time_tolerance".into(), required(safety, "time_tolerance", "safety")?.clone());
        copy(safety, &mut core_safety, &["tau_rate_max"]);
    } else {
        let d = flexjoint_core::GuardParams::DEFAULT;
        core_safety.insert("policy".into(), Value::String("zero".into()));
        core_safety.insert("max_abs_state".into(), Value::Array(d.max_abs_state.iter().map(|&x| Value::Float(x)).collect()));
        core_safety.insert("time_tolerance".into(), Value::Float(d.time_tolerance));
    }
    core.insert("safety".into(), Value::Table(core_safety));
    core.insert("reference".into(), terms(required(reference, "q_d", "reference")?, "reference.q_d", "step")?);
    Ok(core)
}

/// The controller configuration and the fault-safe step's checks of a scenario given as TOML
/// text; the error names the key.
pub fn controller_config(text: &str) -> Result<(ControllerConfig, GuardParams), String> {
    let file: Table = text.parse().map_err(|e: toml::de::Error| format!("scenario TOML: {}", e.message()))?;
    let core = core_tables(&file)?;
    let view = TomlView(&core);
    Ok((spec::controller_config(&view)?, spec::guard_params(&view)?))
}
