//! Batch overrides: a scalar parameter of a [`RunSpec`] addressed by its scenario path, and a
//! base spec with some of them set per run ([`Overrides`]).

use crate::control::{MotorLaw, Switching};
use crate::error::ConfigError;
use crate::friction::Friction;
use crate::plant::PlantParams;
use crate::run_spec::{RunSource, RunSpec};
use crate::signal::{Signal, Term, MAX_TERMS};

/// `controller.dob.cutoff`, `disturbance.tau_f[0].amplitude`).
/// A scalar parameter of a [`RunSpec`] addressed by its scenario path (e.g. `plant.K`,
/// `controller.dob.cutoff`, `disturbance.tau_f[0].amplitude`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// `plant.{M, mgl, K, D, B}` (index 0..5 in that order).
    Plant(u8),
    /// `model.{M, mgl, K, D, B}`.
    Model(u8),
    /// `controller.B0`.
    B0,
    /// `controller.link.kp`.
    LinkKp,
    /// `controller.link.kd`.
    LinkKd,
    /// `controller.dob.order` (an integer).
    DobOrder,
    /// `controller.dob.cutoff`.
    DobCutoff,
    /// `controller.idapbc.{Kp_prime, Kd, Kf}` (law `paper`, index 0..3).
    PaperGain(u8),
    /// `controller.idapbc.{Kp, r4, r5}` (law `matched`, index 0..3).
    MatchedGain(u8),
    /// `controller.ismc.d_max`.
    DMax,
    /// `controller.ismc.phi`.
    Phi,
    /// `controller.ismc.{k1, k2}` (super-twisting, index 0..2).
    SuperTwisting(u8),
    /// `actuator.tau_max`.
    TauMax,
    /// `sensor.{noise_q, noise_dq, noise_th, noise_dth}`.
    SensorNoise(u8),
    /// `sensor.counts_per_rev` (an integer).
    SensorCounts,
    /// `sensor.delay` (an integer).
    SensorDelay,
    /// `sensor.seed` (an integer below 2^53, exact in f64).
    SensorSeed,
    /// `friction.{viscous, coulomb, speed}`.
    Friction(u8),
    /// `initial.{q, dq, th, dth}`.
    Initial(u8),
    /// `sim.max_abs`.
    MaxAbs,
    /// `sim.metrics_from`.
    MetricsFrom,
    /// A term of a signal: `which` 0 = reference.q_d, 1 = disturbance.tau_f,
    /// 2 = disturbance.tau_ext; `field` 0..5 = amplitude, omega, phase, t0, duration.
    Term { which: u8, term: u8, field: u8 },
}

const PLANT_KEYS: [&str; 5] = ["M", "mgl", "K", "D", "B"];
const PLANT_PATHS: [&str; 5] = ["plant.M", "plant.mgl", "plant.K", "plant.D", "plant.B"];
const MODEL_PATHS: [&str; 5] = ["model.M", "model.mgl", "model.K", "model.D", "model.B"];
const INITIAL_PATHS: [&str; 4] = ["initial.q", "initial.dq", "initial.th", "initial.dth"];
const SIGNAL_PATHS: [&str; 3] = ["reference.q_d", "disturbance.tau_f", "disturbance.tau_ext"];
const TERM_FIELDS: [&str; 5] = ["amplitude", "omega", "phase", "t0", "duration"];

impl Param {
    /// Parses a scenario path; `None` if it names no parameter that can vary within a batch
    /// (the time grid `sim.Ts`, `sim.T`, `sim.substeps` is shared by the runs of a batch).
    pub fn parse(path: &str) -> Option<Param> {
        let index = |keys: &[&str], key: &str| keys.iter().position(|k| *k == key).map(|i| i as u8);
        if let Some(key) = path.strip_prefix("plant.") {
            return index(&PLANT_KEYS, key).map(Param::Plant);
        }
        if let Some(key) = path.strip_prefix("model.") {
            return index(&PLANT_KEYS, key).map(Param::Model);
        }
        if let Some(key) = path.strip_prefix("initial.") {
            return index(&["q", "dq", "th", "dth"], key).map(Param::Initial);
        }
        if let Some(key) = path.strip_prefix("sensor.") {
            return match key {
                "counts_per_rev" => Some(Param::SensorCounts),
                "delay" => Some(Param::SensorDelay),
                "seed" => Some(Param::SensorSeed),
                _ => index(&["noise_q", "noise_dq", "noise_th", "noise_dth"], key).map(Param::SensorNoise),
            };
        }
        if let Some(key) = path.strip_prefix("friction.") {
            return index(&["viscous", "coulomb", "speed"], key).map(Param::Friction);
        }
        if let Some(key) = path.strip_prefix("controller.idapbc.") {
            return index(&["Kp_prime", "Kd", "Kf"], key)
                .map(Param::PaperGain)
                .or_else(|| index(&["Kp", "r4", "r5"], key).map(Param::MatchedGain));
        }
        match path {
            "controller.B0" => return Some(Param::B0),
            "controller.link.kp" => return Some(Param::LinkKp),
            "controller.link.kd" => return Some(Param::LinkKd),
            "controller.dob.order" => return Some(Param::DobOrder),
            "controller.dob.cutoff" => return Some(Param::DobCutoff),
            "controller.ismc.d_max" => return Some(Param::DMax),
            "controller.ismc.phi" => return Some(Param::Phi),
            "controller.ismc.k1" => return Some(Param::SuperTwisting(0)),
            "controller.ismc.k2" => return Some(Param::SuperTwisting(1)),
            "actuator.tau_max" => return Some(Param::TauMax),
            "sim.max_abs" => return Some(Param::MaxAbs),
            "sim.metrics_from" => return Some(Param::MetricsFrom),
            _ => {}
        }
        // reference.q_d[i].field, disturbance.tau_f[i].field, or without [i] for term 0.
        for (which, prefix) in SIGNAL_PATHS.iter().enumerate() {
            let Some(rest) = path.strip_prefix(prefix) else { continue };
            let (term, field) = if let Some(rest) = rest.strip_prefix('[') {
                let (number, field) = rest.split_once("].")?;
                (number.parse::<u8>().ok()?, field)
            } else {
                (0, rest.strip_prefix('.')?)
            };
            if term as usize >= MAX_TERMS {
                return None;
            }
            let field = index(&TERM_FIELDS, field)?;
            return Some(Param::Term { which: which as u8, term, field });
        }
        None
    }

    /// The scenario path of this parameter (term paths with their index).
    pub fn path(&self) -> &'static str {
        match *self {
            Param::Plant(i) => PLANT_PATHS[i as usize],
            Param::Model(i) => MODEL_PATHS[i as usize],
            Param::B0 => "controller.B0",
            Param::LinkKp => "controller.link.kp",
            Param::LinkKd => "controller.link.kd",
            Param::DobOrder => "controller.dob.order",
            Param::DobCutoff => "controller.dob.cutoff",
            Param::PaperGain(i) => ["controller.idapbc.Kp_prime", "controller.idapbc.Kd", "controller.idapbc.Kf"][i as usize],
            Param::MatchedGain(i) => ["controller.idapbc.Kp", "controller.idapbc.r4", "controller.idapbc.r5"][i as usize],
            Param::DMax => "controller.ismc.d_max",
            Param::Phi => "controller.ismc.phi",
            Param::SuperTwisting(i) => ["controller.ismc.k1", "controller.ismc.k2"][i as usize],
            Param::TauMax => "actuator.tau_max",
            Param::SensorNoise(i) => ["sensor.noise_q", "sensor.noise_dq", "sensor.noise_th", "sensor.noise_dth"][i as usize],
            Param::SensorCounts => "sensor.counts_per_rev",
            Param::SensorDelay => "sensor.delay",
            Param::SensorSeed => "sensor.seed",
            Param::Friction(i) => ["friction.viscous", "friction.coulomb", "friction.speed"][i as usize],
            Param::Initial(i) => INITIAL_PATHS[i as usize],
            Param::MaxAbs => "sim.max_abs",
            Param::MetricsFrom => "sim.metrics_from",
            Param::Term { which, .. } => SIGNAL_PATHS[which as usize],
        }
    }

    /// Sets this parameter of `spec` to `value`. Errors when the parameter does not exist in
    /// this composition (DOB or ISMC off, gain of the other motor law, missing signal term) or
    /// the value is not representable (a non-integral DOB order); ranges are checked when the
    /// run is built ([`RunSpec::build`]).
    pub fn set(&self, spec: &mut RunSpec, value: f64) -> Result<(), ConfigError> {
        fn plant_field(p: &mut PlantParams, i: u8) -> &mut f64 {
            match i {
                0 => &mut p.m,
                1 => &mut p.mgl,
                2 => &mut p.k,
                3 => &mut p.d,
                _ => &mut p.b,
            }
        }
        let c = &mut spec.controller;
        match *self {
            Param::Plant(i) => *plant_field(&mut spec.plant, i) = value,
            Param::Model(i) => *plant_field(&mut c.model, i) = value,
            Param::B0 => c.b0 = value,
            Param::LinkKp => c.link.kp = value,
            Param::LinkKd => c.link.kd = value,
            Param::DobOrder | Param::DobCutoff => {
                let Some(dob) = c.dob.as_mut() else {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.dob.enabled is false" });
                };
                if *self == Param::DobCutoff {
                    dob.cutoff = value;
                } else if value.fract() == 0.0 && (1.0..=6.0).contains(&value) {
                    dob.order = value as usize;
                } else {
                    return Err(ConfigError { field: self.path(), value, allowed: "integers 1 ..= 6" });
                }
            }
            Param::PaperGain(i) => match &mut c.motor {
                MotorLaw::Paper { kp_prime, kd, kf } => *[kp_prime, kd, kf][i as usize] = value,
                MotorLaw::Matched { .. } => {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: not a gain of law 'matched'" })
                }
            },
            Param::MatchedGain(i) => match &mut c.motor {
                MotorLaw::Matched { kp, r4, r5 } => *[kp, r4, r5][i as usize] = value,
                MotorLaw::Paper { .. } => {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: not a gain of law 'paper'" })
                }
            },
            Param::SuperTwisting(i) => match c.ismc.as_mut().map(|m| &mut m.switching) {
                Some(Switching::SuperTwisting { k1, k2 }) => *[k1, k2][i as usize] = value,
                _ => {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.ismc.switching is not 'super_twisting'" })
                }
            },
            Param::TauMax => c.tau_max = Some(value),
            Param::SensorNoise(i) => spec.sensor.noise_std[i as usize] = value,
            Param::SensorCounts | Param::SensorDelay | Param::SensorSeed => {
                let limit = match self {
                    Param::SensorCounts => (1u64 << 31) as f64,
                    Param::SensorDelay => crate::sensor::MAX_DELAY as f64,
                    _ => ((1u64 << 53) - 1) as f64,
                };
                if !(value.fract() == 0.0 && (0.0..=limit).contains(&value)) {
                    return Err(ConfigError { field: self.path(), value, allowed: "integers in range (seeds below 2^53 in a batch)" });
                }
                match self {
                    Param::SensorCounts => spec.sensor.counts_per_rev = value as u32,
                    Param::SensorDelay => spec.sensor.delay = value as usize,
                    _ => spec.sensor.seed = value as u64,
                }
            }
            Param::Friction(i) => {
                let f = spec.friction.get_or_insert(Friction { viscous: 0.0, coulomb: 0.0, speed: 0.01 });
                *[&mut f.viscous, &mut f.coulomb, &mut f.speed][i as usize] = value;
            }
            Param::DMax | Param::Phi => {
                let Some(ismc) = c.ismc.as_mut() else {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.ismc.enabled is false" });
                };
                if *self == Param::DMax {
                    ismc.d_max = value;
                } else if let Switching::Sat { phi } = &mut ismc.switching {
                    *phi = value;
                } else {
                    return Err(ConfigError { field: self.path(), value, allowed: "nothing: controller.ismc.switching is 'sign'" });
                }
            }
            Param::Initial(i) => spec.sim.x0[i as usize] = value,
            Param::MaxAbs => spec.sim.max_abs = value,
            Param::MetricsFrom => spec.window_start = value,
            Param::Term { which, term, field } => {
                let signal = match which {
                    0 => &mut c.reference,
                    1 => &mut spec.disturbances.tau_f,
                    _ => &mut spec.disturbances.tau_ext,
                };
                let mut terms: [Term; MAX_TERMS] = [Term::ZERO; MAX_TERMS];
                let n = signal.terms().len();
                if term as usize >= n {
                    return Err(ConfigError { field: self.path(), value: term as f64, allowed: "indices of existing terms" });
                }
                terms[..n].copy_from_slice(signal.terms());
                let t = &mut terms[term as usize];
                *[&mut t.amplitude, &mut t.omega, &mut t.phase, &mut t.t0, &mut t.duration][field as usize] = value;
                *signal = Signal::new(SIGNAL_PATHS[which as usize], &terms[..n])?;
            }
        }
        Ok(())
    }
}

/// A base spec with some parameters overridden per run: `columns[j][i]` is the value of
/// `params[j]` in run `i`.
#[derive(Debug, Clone)]
pub struct Overrides<'a> {
    pub base: RunSpec,
    pub params: &'a [Param],
    pub columns: &'a [&'a [f64]],
}

impl RunSource for Overrides<'_> {
    fn len(&self) -> usize {
        self.columns.first().map_or(1, |c| c.len())
    }
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        let mut spec = self.base;
        for (param, column) in self.params.iter().zip(self.columns) {
            param.set(&mut spec, column[index])?;
        }
        Ok(spec)
    }
}

