//! The one reader of a controller's keys: [`controller_config`] builds a [`ControllerConfig`]
//! from the flat scenario tables that `flexjoint.scenario.Scenario.to_core` produces, through a
//! small key-value view ([`KeyValues`]); [`guard_params`] the checks of the fault-safe step. The Python bindings implement the view for a `dict`,
//! the C ABI for a TOML table; both read the same keys with the same messages.

use crate::control::{DobInput, DobParams, FaultPolicy, GuardParams, IsmcParams, LinkPd, MotorLaw, Switching};
use crate::error::ConfigError;
use crate::signal::{Signal, Term, TermKind};
use crate::{ControllerConfig, PlantParams};

/// A table of named values. `path` is the dotted path of the table, for messages: a missing key
/// is `"{path}.{key}: missing"`, a value of the wrong type `"{path}.{key}: <what was wrong>"`.
pub trait KeyValues: Sized {
    type Error;
    /// An error with this message.
    fn error(message: String) -> Self::Error;
    /// A real number (an integer is accepted).
    fn number(&self, key: &str, path: &str) -> Result<f64, Self::Error>;
    /// A real number, or none (the view decides what "none" is: a `None`, an absent key).
    fn optional_number(&self, key: &str, path: &str) -> Result<Option<f64>, Self::Error>;
    /// A non-negative integer.
    fn count(&self, key: &str, path: &str) -> Result<usize, Self::Error>;
    fn flag(&self, key: &str, path: &str) -> Result<bool, Self::Error>;
    fn text(&self, key: &str, path: &str) -> Result<String, Self::Error>;
    /// A list of real numbers.
    fn numbers(&self, key: &str, path: &str) -> Result<Vec<f64>, Self::Error>;
    /// A sub-table; `None` when it is absent or none.
    fn table(&self, key: &str, path: &str) -> Result<Option<Self>, Self::Error>;
    /// A list of tables (the terms of a signal).
    fn tables(&self, key: &str, path: &str) -> Result<Vec<Self>, Self::Error>;
}

/// A [`ConfigError`] as the view's error.
pub fn config_error<K: KeyValues>(e: ConfigError) -> K::Error {
    K::error(format!("{e}"))
}

/// A sub-table that must be there.
pub fn required_table<K: KeyValues>(dict: &K, key: &str, path: &str) -> Result<K, K::Error> {
    dict.table(key, path)?.ok_or_else(|| K::error(format!("{path}.{key}: missing")))
}

/// M, mgl, K, D, B of a plant or model table (not yet checked).
pub fn plant_params<K: KeyValues>(dict: &K, path: &str) -> Result<PlantParams, K::Error> {
    Ok(PlantParams {
        m: dict.number("M", path)?,
        mgl: dict.number("mgl", path)?,
        k: dict.number("K", path)?,
        d: dict.number("D", path)?,
        b: dict.number("B", path)?,
    })
}

/// A signal from its list of term tables; `field` names it in messages (`reference.q_d`).
pub fn signal<K: KeyValues>(terms: &[K], field: &'static str) -> Result<Signal, K::Error> {
    let mut parsed = Vec::with_capacity(terms.len());
    for term in terms {
        let kind = term.text("kind", field)?;
        let kind = match kind.as_str() {
            "constant" => TermKind::Constant,
            "step" => TermKind::Step,
            "sine" => TermKind::Sine,
            "quintic" => TermKind::Quintic,
            other => return Err(K::error(format!("{field}.kind = {other:?}: allowed values are constant, step, sine, quintic"))),
        };
        parsed.push(Term {
            kind,
            amplitude: term.number("amplitude", field)?,
            omega: term.number("omega", field)?,
            phase: term.number("phase", field)?,
            t0: term.number("t0", field)?,
            duration: term.number("duration", field)?,
        });
    }
    Signal::new(field, &parsed).map_err(config_error::<K>)
}

fn motor_law<K: KeyValues>(c: &K) -> Result<MotorLaw, K::Error> {
    let law = c.text("law", "controller")?;
    let gains = required_table(c, "gains", "controller")?;
    let path = "controller.idapbc";
    match law.as_str() {
        "paper" => Ok(MotorLaw::Paper {
            kp_prime: gains.number("Kp_prime", path)?,
            kd: gains.number("Kd", path)?,
            kf: gains.number("Kf", path)?,
        }),
        "matched" => Ok(MotorLaw::Matched { kp: gains.number("Kp", path)?, r4: gains.number("r4", path)?, r5: gains.number("r5", path)? }),
        other => Err(K::error(format!("controller.idapbc.law = {other:?}: allowed values are paper, matched"))),
    }
}

fn dob_params<K: KeyValues>(c: &K) -> Result<Option<DobParams>, K::Error> {
    let Some(d) = c.table("dob", "controller")? else { return Ok(None) };
    let input = d.text("input", "controller.dob")?;
    let input = match input.as_str() {
        "command" => DobInput::Command,
        "measured" => DobInput::Measured,
        other => return Err(K::error(format!("controller.dob.input = {other:?}: allowed values are command, measured"))),
    };
    Ok(Some(DobParams { order: d.count("order", "controller.dob")?, cutoff: d.number("cutoff", "controller.dob")?, input }))
}

fn ismc_params<K: KeyValues>(c: &K) -> Result<Option<IsmcParams>, K::Error> {
    let Some(d) = c.table("ismc", "controller")? else { return Ok(None) };
    let path = "controller.ismc";
    let switching = d.text("switching", path)?;
    let switching = match switching.as_str() {
        "sign" => Switching::Sign,
        "sat" => Switching::Sat { phi: d.number("phi", path)? },
        "super_twisting" => Switching::SuperTwisting { k1: d.number("k1", path)?, k2: d.number("k2", path)? },
        other => {
            return Err(K::error(format!("controller.ismc.switching = {other:?}: allowed values are sign, sat, super_twisting")))
        }
    };
    Ok(Some(IsmcParams { d_max: d.number("d_max", path)?, switching }))
}

/// The controller of a scenario: `sim.Ts`, the `model` table, the `controller` table and the
/// `reference` terms of the flat form `Scenario.to_core` produces. Not yet checked: that is
/// [`crate::Controller::new`]'s work.
pub fn controller_config<K: KeyValues>(root: &K) -> Result<ControllerConfig, K::Error> {
    let model = plant_params(&required_table(root, "model", "scenario")?, "model")?;
    let ts = required_table(root, "sim", "scenario")?.number("Ts", "sim")?;
    let c = required_table(root, "controller", "scenario")?;
    Ok(ControllerConfig {
        ts,
        model,
        b0: c.number("B0", "controller")?,
        reference: signal(&root.tables("reference", "scenario")?, "reference.q_d")?,
        link: LinkPd { kp: c.number("kp", "controller.link")?, kd: c.number("kd", "controller.link")? },
        dob: dob_params(&c)?,
        gravity_ff: c.flag("gravity_ff", "controller")?,
        motor: motor_law(&c)?,
        ismc: ismc_params(&c)?,
        tau_max: c.optional_number("tau_max", "actuator")?,
        reference_rate: c.number("reference_rate", "actuator")?,
    })
}

/// The checks and limits of the fault-safe per-step controller: the `safety` table (as
/// `Scenario.to_core` writes it), with the output limit `actuator.tau_max`.
pub fn guard_params<K: KeyValues>(root: &K) -> Result<GuardParams, K::Error> {
    let s = required_table(root, "safety", "scenario")?;
    let c = required_table(root, "controller", "scenario")?;
    let policy = s.text("policy", "safety")?;
    let policy = match policy.as_str() {
        "hold" => FaultPolicy::Hold,
        "zero" => FaultPolicy::Zero,
        "ramp" => FaultPolicy::Ramp,
        other => return Err(K::error(format!("safety.policy = {other:?}: allowed values are hold, zero, ramp"))),
    };
    let max = s.numbers("max_abs_state", "safety")?;
    let max_abs_state: [f64; 4] =
        max.try_into().map_err(|_| K::error("safety.max_abs_state: expected 4 values (q, dq, th, dth)".into()))?;
    Ok(GuardParams {
        policy,
        max_abs_state,
        time_tolerance: s.number("time_tolerance", "safety")?,
        tau_max: c.optional_number("tau_max", "actuator")?,
        tau_rate_max: s.optional_number("tau_rate_max", "safety")?,
    })
}
