//! The typed scenario: every value a run or a controller reads, set key by key through the
//! schema's setters ([`struct@super::KEYS`]), checked as a whole ([`ScenarioSpec::check`]) and turned
//! into the core's typed parts ([`ScenarioSpec::run_spec`], [`ScenarioSpec::guard_params`]).

use super::{py_float, Default, Key, Part, Set, TermKey, KEYS, PLANT_PARAMS};
use crate::control::{ControllerConfig, DobParams, FaultPolicy, GuardParams, IsmcParams, MotorLaw, Switching};
use crate::friction::Friction;
use crate::plant::PlantParams;
use crate::run_spec::RunSpec;
use crate::sensor::SensorParams;
use crate::signal::{Signal, Term, MAX_TERMS};
use crate::sim::{Disturbances, SimConfig};

/// Most control periods one run may have (an hour at Ts = 1e-5 s fits).
pub const MAX_STEPS: f64 = 1e9;

/// A scenario as typed values: the core's typed parts, whole where a scenario table is one of
/// them, so that a key's setter writes the field the run reads. Build it with
/// [`ScenarioSpec::default`] (every key's default) and the schema's setters; a reader
/// ([`super::read`]) does both.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScenarioSpec {
    pub plant: PlantParams,
    /// The values of the controller's model keys the scenario sets ([`ScenarioSpec::model_set`]).
    pub model: PlantParams,
    /// Bit i: the model key of `PLANT_PARAMS[i]` is set; the others follow the plant.
    pub model_set: u64,
    /// Physical plant = plant x these factors, parameter by parameter.
    pub mismatch: PlantParams,
    /// The time grid (its `steps` come from `t` and `ts`), initial state, divergence limit.
    pub sim: SimConfig,
    /// Horizon [s].
    pub t: f64,
    pub metrics_from: f64,
    pub disturbances: Disturbances,
    pub sensor: SensorParams,
    pub friction: Friction,
    /// The fault-safe step's checks (its `tau_max` is the actuator's, set by `guard_params`).
    pub safety: GuardParams,
    /// The controller's own values (B0, link law, reference, actuator); its time step, model,
    /// observer, motor law and ISMC are assembled by [`ScenarioSpec::controller_config`].
    pub controller: ControllerConfig,
    pub dob_enabled: bool,
    pub dob: DobParams,
    /// `controller.idapbc.law = "matched"`.
    pub matched_law: bool,
    /// Kp_prime, Kd, Kf (law `paper`).
    pub paper_gains: [f64; 3],
    /// Kp, r4, r5 (law `matched`).
    pub matched_gains: [f64; 3],
    pub ismc_enabled: bool,
    /// The ISMC's values; its switching function is assembled from the three below.
    pub ismc: IsmcParams,
    /// Index in `controller.ismc.switching`'s choices: sign, sat, super_twisting.
    pub switching: usize,
    pub phi: f64,
    pub k1: f64,
    pub k2: f64,
}

/// Every field before the defaults are set; each is overwritten by its key's default.
fn blank() -> ScenarioSpec {
    let controller = ControllerConfig::paper_proposed(0.0);
    ScenarioSpec {
        plant: PlantParams::PAPER,
        model: PlantParams::PAPER,
        model_set: 0,
        mismatch: PlantParams::PAPER,
        sim: SimConfig { ts: 0.0, substeps: 0, steps: 0, x0: [0.0; 4], max_abs: 0.0 },
        t: 0.0,
        metrics_from: 0.0,
        disturbances: Disturbances::default(),
        sensor: SensorParams::IDEAL,
        friction: Friction { viscous: 0.0, coulomb: 0.0, speed: 0.0 },
        safety: GuardParams::DEFAULT,
        dob: controller.dob.expect("the proposed controller has a DOB"),
        ismc: controller.ismc.expect("the proposed controller has an ISMC"),
        controller,
        dob_enabled: false,
        matched_law: false,
        paper_gains: [0.0; 3],
        matched_gains: [0.0; 3],
        ismc_enabled: false,
        switching: 0,
        phi: 0.0,
        k1: 0.0,
        k2: 0.0,
    }
}

impl core::default::Default for ScenarioSpec {
    /// Every key at its default (the schema's, through the keys' own setters).
    fn default() -> Self {
        let mut spec = blank();
        for key in KEYS.iter() {
            spec.set_default(key);
        }
        spec
    }
}

impl ScenarioSpec {
    /// Sets `key` to its default (a key whose default is none is left unset).
    pub fn set_default(&mut self, key: &Key) {
        match (key.set, key.default) {
            (Set::Float(_) | Set::Plant(..), Default::Float(x)) => self.set_number(key, Some(x)),
            (Set::Optional(_) | Set::Plant(Part::Model, _), Default::None) => self.set_number(key, None),
            (Set::Int(f), Default::Int(i)) => f(self, i),
            (Set::Bool(f), Default::Bool(b)) => f(self, b),
            (Set::Choice(f), Default::Str(name)) => f(self, key.rule.choice(name).expect("a default is one of the choices")),
            (Set::Signal(f), Default::Signal(x)) => *f(self) = level_signal(key.path, x),
            _ => {} // plant.* (the preset's), keys of the front end
        }
    }

    /// Sets the number key `key` (checked against its rule by the caller); None unsets a key
    /// whose default is none. Keys of other kinds are left alone.
    pub fn set_number(&mut self, key: &Key, x: Option<f64>) {
        match (key.set, x) {
            (Set::Float(f), Some(x)) => f(self, x),
            (Set::Optional(f), x) => f(self, x),
            (Set::Int(f), Some(x)) => f(self, x as i64),
            (Set::Plant(Part::Plant, i), Some(x)) => (PLANT_PARAMS[i].set)(&mut self.plant, x),
            (Set::Plant(Part::Mismatch, i), Some(x)) => (PLANT_PARAMS[i].set)(&mut self.mismatch, x),
            (Set::Plant(Part::Model, i), Some(x)) => {
                (PLANT_PARAMS[i].set)(&mut self.model, x);
                self.model_set |= 1 << i;
            }
            (Set::Plant(Part::Model, i), None) => self.model_set &= !(1 << i),
            _ => {}
        }
    }

    /// The signal at `path` (`disturbance.tau_f`).
    pub fn signal(&self, path: &str) -> &Signal {
        match path {
            "reference.q_d" => &self.controller.reference,
            "disturbance.tau_f" => &self.disturbances.tau_f,
            _ => &self.disturbances.tau_ext,
        }
    }

    /// Sets a number of term `index` of the signal at `path` (the term exists: see
    /// [`super::Address::unused`]); the number has passed its key's rule, so only a quintic's
    /// duration of 0 can fail.
    pub fn set_term(&mut self, path: &'static str, index: usize, key: &TermKey, x: f64) -> Result<(), String> {
        let signal = match path {
            "reference.q_d" => &mut self.controller.reference,
            "disturbance.tau_f" => &mut self.disturbances.tau_f,
            _ => &mut self.disturbances.tau_ext,
        };
        let mut terms = [Term::ZERO; MAX_TERMS];
        let n = signal.terms().len();
        terms[..n].copy_from_slice(signal.terms());
        if let (Some(field), Some(term)) = (key.field, terms[..n].get_mut(index)) {
            *field(term) = x;
        }
        *signal = signal_of(path, &terms[..n])?;
        Ok(())
    }

    /// The controller's model: the model keys set, else the plant's values.
    pub fn model(&self) -> PlantParams {
        let mut m = self.plant;
        for (_, p) in PLANT_PARAMS.iter().enumerate().filter(|(i, _)| self.model_set & (1 << i) != 0) {
            (p.set)(&mut m, (p.get)(&self.model));
        }
        m
    }

    /// The physical plant: the plant's values times the mismatch factors.
    pub fn physical_plant(&self) -> PlantParams {
        let mut p = self.plant;
        for param in PLANT_PARAMS {
            (param.set)(&mut p, (param.get)(&self.plant) * (param.get)(&self.mismatch));
        }
        p
    }

    /// Makes the model explicit (every model key set to its effective value), so that later
    /// changes of the plant change the true plant only, as batch overrides do.
    pub fn freeze_model(&mut self) {
        self.model = self.model();
        self.model_set = (1 << PLANT_PARAMS.len()) - 1;
    }

    /// Control periods of the run: T / Ts, rounded.
    pub fn steps(&self) -> f64 {
        (self.t / self.sim.ts).round()
    }

    /// The latest start of the metrics window that still holds a control period: the start of
    /// the last period, (steps - 1) Ts [s].
    pub fn metrics_from_limit(&self) -> f64 {
        (self.steps() - 1.0) * self.sim.ts
    }

    /// The checks between keys (each key's own range is checked when it is set).
    pub fn check(&self) -> Result<(), String> {
        if self.sim.ts > self.t {
            return Err(format!("sim.Ts = {}: allowed values are <= sim.T = {}", py_float(self.sim.ts), py_float(self.t)));
        }
        if self.steps() > MAX_STEPS {
            return Err(format!("sim.T / sim.Ts = {:.3e} periods: allowed at most 1e+09", self.steps()));
        }
        if self.metrics_from > self.metrics_from_limit() {
            return Err(self.metrics_from_error());
        }
        if self.safety.policy == FaultPolicy::Ramp && self.safety.tau_rate_max.is_none() {
            return Err("safety.policy = 'ramp': needs safety.tau_rate_max, the rate of the ramp [N m/s]".into());
        }
        if self.dob_enabled && !(self.model().d > 0.0) {
            return Err("model.D = 0 with controller.dob.enabled: allowed values are > 0 (G_n^-1 is improper for D = 0)".into());
        }
        Ok(())
    }

    /// Why a metrics window starting at `sim.metrics_from` would hold no data.
    pub fn metrics_from_error(&self) -> String {
        format!(
            "sim.metrics_from = {}: allowed values are < sim.T = {}, at most {} (the start of the last control period), so that the metrics window holds data",
            py_float(self.metrics_from),
            py_float(self.t),
            g10(self.metrics_from_limit())
        )
    }

    /// Why this scenario does not read `key` (a block switched off, the other law's gain, a
    /// switching function that has no use for it), or None when it does.
    pub fn unused(&self, key: &Key) -> Option<String> {
        let (table, name) = (key.table(), key.name());
        let switching = ["sign", "sat", "super_twisting"][self.switching];
        match table {
            "controller.dob" if !self.dob_enabled => Some("controller.dob.enabled is false in this scenario".into()),
            "controller.ismc" if !self.ismc_enabled => Some("controller.ismc.enabled is false in this scenario".into()),
            "controller.ismc" if name == "phi" && switching != "sat" => Some("phi is used only with controller.ismc.switching = 'sat'".into()),
            "controller.ismc" if (name == "k1" || name == "k2") && switching != "super_twisting" => {
                Some(format!("{name} is used only with controller.ismc.switching = 'super_twisting'"))
            }
            "controller.idapbc" => {
                let (law, gains) = super::LAW_KEYS[self.matched_law as usize];
                (!gains.contains(&name)).then(|| format!("not a gain of law '{law}'; its gains are {}", gains.join(", ")))
            }
            _ => None,
        }
    }

    /// The controller's configuration.
    pub fn controller_config(&self) -> ControllerConfig {
        let motor = if self.matched_law {
            let [kp, r4, r5] = self.matched_gains;
            MotorLaw::Matched { kp, r4, r5 }
        } else {
            let [kp_prime, kd, kf] = self.paper_gains;
            MotorLaw::Paper { kp_prime, kd, kf }
        };
        let switching = match self.switching {
            0 => Switching::Sign,
            1 => Switching::Sat { phi: self.phi },
            _ => Switching::SuperTwisting { k1: self.k1, k2: self.k2 },
        };
        ControllerConfig {
            ts: self.sim.ts,
            model: self.model(),
            dob: self.dob_enabled.then_some(self.dob),
            motor,
            ismc: self.ismc_enabled.then_some(IsmcParams { switching, ..self.ismc }),
            ..self.controller
        }
    }

    /// Everything one run needs: the physical plant (plant x mismatch), the controller, the
    /// time grid, the disturbances, the sensor and the friction (None when both coefficients
    /// are 0).
    pub fn run_spec(&self) -> RunSpec {
        let friction = (self.friction.viscous != 0.0 || self.friction.coulomb != 0.0).then_some(self.friction);
        // A sensor without noise, quantisation or delay measures exactly, whatever its seed.
        let s = self.sensor;
        let ideal = s.noise_std == [0.0; 4] && s.counts_per_rev == 0 && s.delay == 0;
        RunSpec {
            plant: self.physical_plant(),
            controller: self.controller_config(),
            sim: SimConfig { steps: self.steps() as usize, ..self.sim },
            disturbances: self.disturbances,
            window_start: self.metrics_from,
            sensor: if ideal { SensorParams::IDEAL } else { s },
            friction,
        }
    }

    /// The checks and limits of the fault-safe per-step controller, with the output limit
    /// `actuator.tau_max`.
    pub fn guard_params(&self) -> GuardParams {
        GuardParams { tau_max: self.controller.tau_max, ..self.safety }
    }
}

/// A signal from its terms, or the message naming the term that cannot be one (a quintic
/// without a duration).
pub fn signal_of(path: &'static str, terms: &[Term]) -> Result<Signal, String> {
    Signal::new(path, terms).map_err(|_| {
        let i = terms.iter().position(|t| t.kind == crate::signal::TermKind::Quintic && !(t.duration > 0.0)).unwrap_or(0);
        format!(
            "{path}[{i}].duration = {}: a quintic needs its duration; allowed values are finite numbers > 0 [s]",
            py_float(terms.get(i).map_or(0.0, |t| t.duration))
        )
    })
}

/// A signal given as a number: a step at t = 0 for the reference, a constant otherwise.
pub fn level_signal(path: &'static str, x: f64) -> Signal {
    let kind = if path == "reference.q_d" { crate::signal::TermKind::Step } else { crate::signal::TermKind::Constant };
    Signal::new(path, &[Term::level(kind, x)]).unwrap_or_else(|_| Signal::zero())
}

/// `x` as Python's `{:.10g}` writes it.
fn g10(x: f64) -> String {
    let s = format!("{:.9e}", x);
    let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    if (-5..10).contains(&exp) {
        let decimals = (9 - exp).max(0) as usize;
        let fixed = format!("{x:.decimals$}");
        let trimmed = if fixed.contains('.') { fixed.trim_end_matches('0').trim_end_matches('.').to_string() } else { fixed };
        return trimmed;
    }
    let m = mantissa.trim_end_matches('0').trim_end_matches('.');
    format!("{m}e{}{:02}", if exp < 0 { '-' } else { '+' }, exp.abs())
}
