//! The scenario schema, defined once: every key of a scenario file with its type, its allowed
//! values (and their text in messages), its default, its one-line doc and how it sets the typed
//! [`ScenarioSpec`] ([`KEYS`], [`TERM_KEYS`]). The Python package builds its validation and its
//! key reference from this table (`flexjoint._core.schema`), the C ABI reads its TOML file
//! with it, and batch overrides set their keys through it ([`Address`]); a file, a
//! `Scenario.with_values` change and an override therefore accept and refuse the same values
//! with the same messages. `docs/architecture.md` shows where a new key goes.
//!
//! Messages name the key and the allowed values (`controller.idapbc.Kp_prime = 3.0: allowed
//! values are finite numbers < 0`); values are written as Python writes them, since that is
//! what most users read.

use std::sync::LazyLock;

use crate::control::{ControllerConfig, DobInput, FaultPolicy, GuardParams};
use crate::plant::PlantParams;
use crate::signal::{Signal, Term, TermKind};

mod read;
pub mod joints;
pub mod robot;
mod spec;

pub use read::{read, Node, Tree, Value};
pub use spec::{ScenarioSpec, MAX_STEPS};

/// What a key holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Float,
    Int,
    Bool,
    Str,
    /// A number or a list of term tables ([`TERM_KEYS`]).
    Signal,
    /// `montecarlo.vary`: a list of tables the Python front end reads.
    Vary,
}

impl Kind {
    /// The name messages and the key reference use.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Float => "float",
            Kind::Int => "int",
            Kind::Bool => "bool",
            Kind::Str => "str",
            Kind::Signal => "signal",
            Kind::Vary => "vary",
        }
    }
}

/// The values a key allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    Any,
    Finite,
    Positive,
    NonNegative,
    Negative,
    NonPositive,
    /// > 0, infinity allowed (no bound).
    Bound,
    /// Finite, in [0, 1).
    Fraction,
    /// Integers lo ..= hi, and how messages write them.
    Ints(i64, i64, &'static str),
    /// One of these strings.
    Choice(&'static [&'static str]),
}

impl Rule {
    /// The allowed values as messages and the key reference write them.
    pub fn allowed(&self) -> String {
        match self {
            Rule::Choice(names) => names.join(", "),
            other => other.allowed_static().into(),
        }
    }

    /// [`Rule::allowed`] for a [`crate::ConfigError`]; a choice is named "the choices".
    pub fn allowed_static(&self) -> &'static str {
        match self {
            Rule::Any => "any",
            Rule::Finite => "finite numbers",
            Rule::Positive => "finite numbers > 0",
            Rule::NonNegative => "finite numbers >= 0",
            Rule::Negative => "finite numbers < 0",
            Rule::NonPositive => "finite numbers <= 0",
            Rule::Bound => "numbers > 0 (inf: no bound)",
            Rule::Fraction => "finite numbers in [0, 1)",
            Rule::Ints(_, _, text) => text,
            Rule::Choice(_) => "the choices of the key",
        }
    }

    /// Whether the number `x` is allowed.
    pub fn allows_number(&self, x: f64) -> bool {
        match *self {
            Rule::Any => true,
            Rule::Finite => x.is_finite(),
            Rule::Positive => x.is_finite() && x > 0.0,
            Rule::NonNegative => x.is_finite() && x >= 0.0,
            Rule::Negative => x.is_finite() && x < 0.0,
            Rule::NonPositive => x.is_finite() && x <= 0.0,
            Rule::Bound => x > 0.0, // NaN fails; inf is no bound
            Rule::Fraction => x.is_finite() && (0.0..1.0).contains(&x),
            Rule::Ints(lo, hi, _) => x.fract() == 0.0 && lo as f64 <= x && x <= hi as f64,
            Rule::Choice(_) => false,
        }
    }

    /// Whether the integer `i` is allowed.
    pub fn allows_int(&self, i: i64) -> bool {
        match *self {
            Rule::Ints(lo, hi, _) => lo <= i && i <= hi,
            _ => self.allows_number(i as f64),
        }
    }

    /// The index of `name` among the choices.
    pub fn choice(&self, name: &str) -> Option<usize> {
        match self {
            Rule::Choice(names) => names.iter().position(|n| *n == name),
            _ => None,
        }
    }
}

/// A key's value when the scenario does not set it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Default {
    /// None: the key has no value (`actuator.tau_max`: no limit), or one that comes from
    /// elsewhere, as its doc says (`plant.K`: the preset's; `model.K`: the plant's).
    None,
    Float(f64),
    Int(i64),
    Bool(bool),
    Str(&'static str),
    /// A signal given as this number.
    Signal(f64),
    /// An empty list (`montecarlo.vary`).
    Empty,
    /// The key must be given (a signal term's `kind` and `amplitude`).
    Required,
}

/// How a key sets the typed specification.
#[derive(Clone, Copy)]
pub enum Set {
    Float(fn(&mut ScenarioSpec, f64)),
    /// A number that may be unset (`None`).
    Optional(fn(&mut ScenarioSpec, Option<f64>)),
    Int(fn(&mut ScenarioSpec, i64)),
    Bool(fn(&mut ScenarioSpec, bool)),
    /// The index of the choice in [`Rule::Choice`].
    Choice(fn(&mut ScenarioSpec, usize)),
    Signal(fn(&mut ScenarioSpec) -> &mut Signal),
    /// A plant parameter ([`PLANT_PARAMS`], by index) of the physical plant, of the
    /// controller's model (None: follows the plant) or of the mismatch factors.
    Plant(Part, usize),
    /// Read by the Python front end only (names, the plant backend, a study's settings).
    FrontEnd,
}

/// Where a plant parameter's key goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Plant,
    Model,
    Mismatch,
}

/// One parameter of the plant (eq. 1): it gives the keys `plant.*`, `model.*` and
/// `mismatch.*`. A new plant parameter is a field of [`PlantParams`] (with its value in each
/// preset) and one row here.
#[derive(Clone, Copy)]
pub struct PlantParam {
    pub name: &'static str,
    pub rule: Rule,
    /// What it is, with its unit.
    pub doc: &'static str,
    pub get: fn(&PlantParams) -> f64,
    pub set: fn(&mut PlantParams, f64),
}

/// The plant's parameters, in the order of the key reference.
pub static PLANT_PARAMS: &[PlantParam] = &[
    PlantParam { name: "M", rule: Rule::Positive, doc: "link inertia [kg m^2]", get: |p| p.m, set: |p, x| p.m = x },
    PlantParam { name: "mgl", rule: Rule::NonNegative, doc: "gravity coefficient [N m]", get: |p| p.mgl, set: |p, x| p.mgl = x },
    PlantParam { name: "K", rule: Rule::Positive, doc: "joint stiffness [N m/rad]", get: |p| p.k, set: |p, x| p.k = x },
    PlantParam { name: "D", rule: Rule::NonNegative, doc: "joint damping [N m s/rad]", get: |p| p.d, set: |p, x| p.d = x },
    PlantParam { name: "B", rule: Rule::Positive, doc: "motor inertia [kg m^2]", get: |p| p.b, set: |p, x| p.b = x },
];

/// A string made once for the schema's table, kept for the life of the program.
fn forever(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

/// The keys of the plant parameters in one table.
fn plant_keys(part: Part) -> Vec<Key> {
    PLANT_PARAMS
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (table, rule, default, doc) = match part {
                Part::Plant => ("plant", p.rule, Default::None, format!("{} (default: preset)", p.doc)),
                Part::Model => ("model", p.rule, Default::None, format!("{} of the controller's model (default: follows plant.{})", p.doc, p.name)),
                Part::Mismatch => {
                    let doc = format!("physical {0} = plant.{0} x this factor; the model keeps plant.{0}", p.name);
                    ("mismatch", Rule::Positive, Default::Float(1.0), doc)
                }
            };
            key(forever(format!("{table}.{}", p.name)), Kind::Float, rule, default, forever(doc), Set::Plant(part, i))
        })
        .collect()
}

/// One key of a scenario file.
#[derive(Clone, Copy)]
pub struct Key {
    /// Dotted path: `controller.dob.order`.
    pub path: &'static str,
    pub kind: Kind,
    pub rule: Rule,
    pub default: Default,
    /// One line for the key reference (docs/scenarios.md).
    pub doc: &'static str,
    pub set: Set,
}

impl Key {
    /// The table the key is in (`controller.dob`; "" at the top level).
    pub fn table(&self) -> &'static str {
        self.path.rsplit_once('.').map_or("", |(t, _)| t)
    }

    /// The key's name in its table.
    pub fn name(&self) -> &'static str {
        self.path.rsplit_once('.').map_or(self.path, |(_, k)| k)
    }

    /// Whether the runs of one override batch may differ in this key: a number the run reads,
    /// not the time grid they share, nor the fault-safe step's checks (a run does not use them).
    pub fn overridable(&self) -> bool {
        matches!(self.kind, Kind::Float | Kind::Int)
            && !matches!(self.set, Set::FrontEnd)
            && !GRID_KEYS.contains(&self.path)
            && self.table() != "safety"
    }
}

/// Keys that fix the time grid or the plant engine: shared by all runs of a batch.
pub const GRID_KEYS: &[&str] = &["sim.Ts", "sim.T", "sim.substeps", "sim.decimate", "sim.backend"];

/// Plant presets by name (erratum E7: units as in `docs/theory.md`).
pub const PRESETS: &[(&str, PlantParams)] = &[("paper", PlantParams::PAPER)];
const PRESET_NAMES: &[&str] = &["paper"];

const SWITCHING: &[&str] = &["sign", "sat", "super_twisting"];
const LAWS: &[&str] = &["paper", "matched"];
const POLICIES: &[&str] = &["hold", "zero", "ramp"];
const DOB_INPUTS: &[&str] = &["command", "measured"];
/// The kinds of a signal term (docs/scenarios.md, "Signals").
pub const TERM_KINDS: &[&str] = &["constant", "step", "sine", "quintic"];
/// The gains of each motor law: a scenario gives those of its law only.
pub const LAW_KEYS: [(&str, [&str; 3]); 2] = [("paper", ["Kp_prime", "Kd", "Kf"]), ("matched", ["Kp", "r4", "r5"])];

const fn key(path: &'static str, kind: Kind, rule: Rule, default: Default, doc: &'static str, set: Set) -> Key {
    Key { path, kind, rule, default, doc, set }
}

const fn float(path: &'static str, rule: Rule, default: f64, doc: &'static str, set: fn(&mut ScenarioSpec, f64)) -> Key {
    key(path, Kind::Float, rule, Default::Float(default), doc, Set::Float(set))
}

const fn optional(path: &'static str, rule: Rule, doc: &'static str, set: fn(&mut ScenarioSpec, Option<f64>)) -> Key {
    key(path, Kind::Float, rule, Default::None, doc, Set::Optional(set))
}

const fn int(path: &'static str, rule: Rule, default: i64, doc: &'static str, set: fn(&mut ScenarioSpec, i64)) -> Key {
    key(path, Kind::Int, rule, Default::Int(default), doc, Set::Int(set))
}

const fn flag(path: &'static str, default: bool, doc: &'static str, set: fn(&mut ScenarioSpec, bool)) -> Key {
    key(path, Kind::Bool, Rule::Any, Default::Bool(default), doc, Set::Bool(set))
}

const fn choice(path: &'static str, names: &'static [&'static str], default: &'static str, doc: &'static str, set: fn(&mut ScenarioSpec, usize)) -> Key {
    key(path, Kind::Str, Rule::Choice(names), Default::Str(default), doc, Set::Choice(set))
}

const fn front(path: &'static str, kind: Kind, rule: Rule, default: Default, doc: &'static str) -> Key {
    key(path, kind, rule, default, doc, Set::FrontEnd)
}

const fn signal(path: &'static str, default: f64, doc: &'static str, set: fn(&mut ScenarioSpec) -> &mut Signal) -> Key {
    key(path, Kind::Signal, Rule::Any, Default::Signal(default), doc, Set::Signal(set))
}

const POS: Rule = Rule::Positive;
const NONNEG: Rule = Rule::NonNegative;

/// Every key of a scenario, in the order of the key reference: these, with the plant
/// parameters' keys of [`PLANT_PARAMS`] after `plant.preset` and after the signals. A key's
/// setter is the one place that knows where its value goes in the typed [`ScenarioSpec`].
pub static KEYS: LazyLock<Vec<Key>> = LazyLock::new(|| {
    let at = |path: &str| FIXED_KEYS.iter().position(|k| k.path == path).expect("a key of the table") + 1;
    let (preset, signals) = (at("plant.preset"), at("disturbance.tau_ext"));
    let mut keys = FIXED_KEYS[..preset].to_vec();
    keys.extend(plant_keys(Part::Plant));
    keys.extend(plant_keys(Part::Model));
    keys.extend_from_slice(&FIXED_KEYS[preset..signals]);
    keys.extend(plant_keys(Part::Mismatch));
    keys.extend_from_slice(&FIXED_KEYS[signals..]);
    keys
});

static FIXED_KEYS: &[Key] = &[
    front("name", Kind::Str, Rule::Any, Default::Str(""), "short identifier"),
    front("description", Kind::Str, Rule::Any, Default::Str(""), "one line for plots and reports"),
    choice("plant.preset", PRESET_NAMES, "paper", "parameter preset", |s, i| s.plant = PRESETS[i].1),
    float("sim.Ts", POS, 1e-4, "control period [s]", |s, x| s.sim.ts = x),
    int("sim.substeps", Rule::Ints(1, 10_000, "integers 1 ..= 10000"), 1, "RK4 steps per period", |s, i| s.sim.substeps = i as usize),
    float("sim.T", POS, 10.0, "horizon [s]", |s, x| s.t = x),
    front("sim.decimate", Kind::Int, Rule::Ints(1, i64::MAX, "integers >= 1"), Default::Int(1), "log every n-th period"),
    float("sim.max_abs", POS, 1e6, "a |state| or |tau_m| beyond this is divergence", |s, x| s.sim.max_abs = x),
    float("sim.metrics_from", NONNEG, 2.0, "start of the metrics window [s]; < sim.T (at most the last period's start)", |s, x| s.metrics_from = x),
    front("sim.backend", Kind::Str, Rule::Choice(&["builtin", "mujoco"]), Default::Str("builtin"), "plant engine: the Rust core, or MuJoCo (docs/backends.md)"),
    float("initial.q", Rule::Finite, 0.0, "q(0)", |s, x| s.sim.x0[0] = x),
    float("initial.dq", Rule::Finite, 0.0, "dq(0)", |s, x| s.sim.x0[1] = x),
    float("initial.th", Rule::Finite, 0.0, "th(0)", |s, x| s.sim.x0[2] = x),
    float("initial.dth", Rule::Finite, 0.0, "dth(0)", |s, x| s.sim.x0[3] = x),
    signal("reference.q_d", 1.0, "link reference [rad]; a number is a step at t = 0", |s| &mut s.controller.reference),
    signal("disturbance.tau_f", 0.0, "matched motor-side torque [N m]; a number is a constant", |s| &mut s.disturbances.tau_f),
    signal("disturbance.tau_ext", 0.0, "mismatched link-side torque [N m]; a number is a constant", |s| &mut s.disturbances.tau_ext),
    float("sensor.noise_q", NONNEG, 0.0, "std of Gaussian noise on q [rad]", |s, x| s.sensor.noise_std[0] = x),
    float("sensor.noise_dq", NONNEG, 0.0, "std of Gaussian noise on dq [rad/s]", |s, x| s.sensor.noise_std[1] = x),
    float("sensor.noise_th", NONNEG, 0.0, "std of Gaussian noise on th [rad]", |s, x| s.sensor.noise_std[2] = x),
    float("sensor.noise_dth", NONNEG, 0.0, "std of Gaussian noise on dth [rad/s]", |s, x| s.sensor.noise_std[3] = x),
    int("sensor.counts_per_rev", Rule::Ints(0, 1 << 31, "integers 0 ..= 2^31"), 0, "encoder counts per revolution on q and th (0: exact angles)",
        |s, i| s.sensor.counts_per_rev = i as u32),
    int("sensor.delay", Rule::Ints(0, crate::sensor::MAX_DELAY as i64, "integers 0 ..= 64"), 0, "measurement delay [control periods]",
        |s, i| s.sensor.delay = i as usize),
    int("sensor.seed", Rule::Ints(0, i64::MAX, "integers 0 ..= 2^63 - 1"), 0, "seed of the noise generator", |s, i| s.sensor.seed = i as u64),
    float("friction.viscous", NONNEG, 0.0, "viscous motor friction b_v [N m s/rad]", |s, x| s.friction.viscous = x),
    float("friction.coulomb", NONNEG, 0.0, "Coulomb motor friction F_c [N m]", |s, x| s.friction.coulomb = x),
    float("friction.speed", POS, 0.01, "smoothing speed v_s of tanh [rad/s]", |s, x| s.friction.speed = x),
    optional("actuator.tau_max", POS, "motor torque limit [N m] (default: none)", |s, x| s.controller.tau_max = x),
    float("actuator.reference_rate", POS, 2.0,
          "with tau_max: how fast the realisable reference returns to q_d after a clip [rad/s] (T-eq. 50)", |s, x| s.controller.reference_rate = x),
    choice("safety.policy", POLICIES, "zero",
           "torque of flexjoint.Controller.step while a fault holds: hold (the last good torque), zero, ramp (to zero at tau_rate_max); docs/deploy_faults.md",
           |s, i| s.safety.policy = [FaultPolicy::Hold, FaultPolicy::Zero, FaultPolicy::Ramp][i]),
    float("safety.max_q", Rule::Bound, 1e3, "a measured |q| beyond this is a bad measurement [rad]", |s, x| s.safety.max_abs_state[0] = x),
    float("safety.max_dq", Rule::Bound, 1e3, "a measured |dq| beyond this is a bad measurement [rad/s]", |s, x| s.safety.max_abs_state[1] = x),
    float("safety.max_th", Rule::Bound, 1e3, "a measured |th| beyond this is a bad measurement [rad]", |s, x| s.safety.max_abs_state[2] = x),
    float("safety.max_dth", Rule::Bound, 1e3, "a measured |dth| beyond this is a bad measurement [rad/s]", |s, x| s.safety.max_abs_state[3] = x),
    float("safety.time_tolerance", Rule::Fraction, 0.5, "largest |t - t_prev - Ts| accepted by a step, as a fraction of Ts",
          |s, x| s.safety.time_tolerance = x),
    optional("safety.tau_rate_max", POS,
             "rate limit on every torque flexjoint.Controller.step returns [N m/s] (default: none; required by policy ramp)",
             |s, x| s.safety.tau_rate_max = x),
    front("montecarlo.vary", Kind::Vary, Rule::Any, Default::Empty,
          "parameters drawn per run: a list of {key, dist, fraction}; key is a real-valued key or a signal term's number, e.g. disturbance.tau_f[0].amplitude"),
    front("montecarlo.error_bound", Kind::Float, POS, Default::Float(0.1), "a run meets the bound if RMS e <= this [rad]"),
    front("montecarlo.worst", Kind::Int, Rule::Ints(0, 100, "integers 0 ..= 100"), Default::Int(5), "worst runs written out for replay"),
    float("controller.B0", POS, 0.11, "desired motor inertia [kg m^2] (eq. 2)", |s, x| s.controller.b0 = x),
    flag("controller.gravity_ff", false, "add g(q_d)/K to the motor reference", |s, b| s.controller.gravity_ff = b),
    float("controller.link.kp", NONNEG, 1.0, "proportional gain [rad/rad]", |s, x| s.controller.link.kp = x),
    float("controller.link.kd", NONNEG, 0.3, "derivative gain [s]", |s, x| s.controller.link.kd = x),
    flag("controller.dob.enabled", true, "the disturbance observer on the link side (eqs. 6-11)", |s, b| s.dob_enabled = b),
    int("controller.dob.order", Rule::Ints(1, 6, "integers 1 ..= 6"), 2, "order m of Q(s)", |s, i| s.dob.order = i as usize),
    float("controller.dob.cutoff", POS, 50.0, "cut-off w of Q(s) [rad/s]", |s, x| s.dob.cutoff = x),
    choice("controller.dob.input", DOB_INPUTS, "command", "what the observer takes as link input",
           |s, i| s.dob.input = [DobInput::Command, DobInput::Measured][i]),
    choice("controller.idapbc.law", LAWS, "paper", "motor law", |s, i| s.matched_law = i == 1),
    float("controller.idapbc.Kp_prime", Rule::Negative, -10.0, "eq. 27 [N m/rad]", |s, x| s.paper_gains[0] = x),
    float("controller.idapbc.Kd", Rule::NonPositive, -5.0, "eq. 27 [N m s/rad]", |s, x| s.paper_gains[1] = x),
    float("controller.idapbc.Kf", Rule::NonPositive, -5.0, "eq. 27 [N m/rad]", |s, x| s.paper_gains[2] = x),
    float("controller.idapbc.Kp", POS, 10.0, "eq. 25 [N m/rad]", |s, x| s.matched_gains[0] = x),
    float("controller.idapbc.r4", NONNEG, 515.0, "eq. 26 damping", |s, x| s.matched_gains[1] = x),
    float("controller.idapbc.r5", NONNEG, 0.0, "eq. 26 damping (R_d PSD only for 0)", |s, x| s.matched_gains[2] = x),
    flag("controller.ismc.enabled", true, "integral sliding mode control around the motor law (eqs. 28-34)", |s, b| s.ismc_enabled = b),
    float("controller.ismc.d_max", NONNEG, 110.0, "switching gain [N m] (eq. 34)", |s, x| s.ismc.d_max = x),
    choice("controller.ismc.switching", SWITCHING, "sign", "switching function", |s, i| s.switching = i),
    float("controller.ismc.phi", POS, 1.0, "boundary-layer width (sat)", |s, x| s.phi = x),
    float("controller.ismc.k1", NONNEG, 1.65, "super-twisting gain k1 (T-eq. 45)", |s, x| s.k1 = x),
    float("controller.ismc.k2", NONNEG, 110.0, "super-twisting gain k2 [N m/s] (T-eq. 45)", |s, x| s.k2 = x),
];

/// One key of a signal term.
#[derive(Clone, Copy)]
pub struct TermKey {
    pub name: &'static str,
    pub rule: Rule,
    pub default: Default,
    pub doc: &'static str,
    /// The number this key sets (None for `kind`).
    pub field: Option<fn(&mut Term) -> &mut f64>,
}

/// The keys of a signal term (`disturbance.tau_f[0].amplitude`).
pub static TERM_KEYS: &[TermKey] = &[
    TermKey { name: "kind", rule: Rule::Choice(TERM_KINDS), default: Default::Required, doc: "constant, step, sine or quintic", field: None },
    TermKey { name: "amplitude", rule: Rule::Finite, default: Default::Required, doc: "level, step height or sine amplitude", field: Some(|t| &mut t.amplitude) },
    TermKey { name: "omega", rule: Rule::Finite, default: Default::Float(0.0), doc: "angular frequency [rad/s] (required by a sine)", field: Some(|t| &mut t.omega) },
    TermKey { name: "phase", rule: Rule::Finite, default: Default::Float(0.0), doc: "phase [rad]", field: Some(|t| &mut t.phase) },
    TermKey { name: "t0", rule: Rule::Finite, default: Default::Float(0.0), doc: "start [s]", field: Some(|t| &mut t.t0) },
    TermKey { name: "duration", rule: NONNEG, default: Default::Float(0.0), doc: "length of a quintic move [s] (> 0 for a quintic)", field: Some(|t| &mut t.duration) },
];

/// The term kind by its index in [`TERM_KINDS`].
pub const TERM_KIND_VALUES: [TermKind; 4] = [TermKind::Constant, TermKind::Step, TermKind::Sine, TermKind::Quintic];

/// The key at `path`.
pub fn key_at(path: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.path == path)
}

/// The tables of the schema, in order, each after its parent ("" for the top level).
pub fn tables() -> Vec<&'static str> {
    TABLES.clone()
}

static TABLES: LazyLock<Vec<&'static str>> = LazyLock::new(|| {
    let mut out: Vec<&'static str> = Vec::new();
    for k in KEYS.iter() {
        let mut table = k.table();
        // A nested table brings its parents (controller.dob -> controller).
        let mut chain = Vec::new();
        loop {
            chain.push(table);
            match table.rsplit_once('.') {
                Some((parent, _)) => table = parent,
                None if !table.is_empty() => table = "",
                None => break,
            }
        }
        for t in chain.into_iter().rev() {
            if !out.contains(&t) {
                out.push(t);
            }
        }
    }
    out
});

/// The names a table may hold: its keys, then its sub-tables (for messages).
pub fn names_in(table: &str) -> Vec<&'static str> {
    let mut names: Vec<&'static str> = KEYS.iter().filter(|k| k.table() == table).map(|k| k.name()).collect();
    for t in tables() {
        let parent = t.rsplit_once('.').map_or(if t.is_empty() { None } else { Some("") }, |(p, _)| Some(p));
        if parent == Some(table) {
            names.push(t.rsplit_once('.').map_or(t, |(_, n)| n));
        }
    }
    names
}

/// A number as Python writes it (`3.0`, `nan`, `inf`, `1e-05`), so that a message reads the
/// same from Python and from the C ABI.
pub fn py_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    if x.fract() == 0.0 && x.abs() < 1e16 {
        return format!("{x:.1}");
    }
    let plain = format!("{x:?}");
    if (x.abs() >= 1e16 || x.abs() < 1e-4) && !plain.contains('e') {
        return py_exponent(format!("{x:e}"));
    }
    py_exponent(plain)
}

/// `1e-5` -> `1e-05`, `1e16` -> `1e+16` (Python's exponent has a sign and two digits).
fn py_exponent(s: String) -> String {
    let Some((mantissa, exp)) = s.split_once('e') else { return s };
    let (sign, digits) = match exp.strip_prefix('-') {
        Some(d) => ('-', d),
        None => ('+', exp),
    };
    format!("{mantissa}e{sign}{digits:0>2}")
}

/// The address of a number a run reads: a key (`plant.K`) or a number of a signal term
/// (`disturbance.tau_f[1].amplitude`; without `[i]`, term 0). Batch overrides and Monte Carlo
/// draws set their values through it.
#[derive(Clone, Copy)]
pub enum Address {
    Key(&'static Key),
    Term { signal: &'static Key, index: usize, term_key: &'static TermKey },
}

impl Address {
    /// Parses a path; the error says what is wrong with it (not prefixed with the path).
    pub fn parse(path: &str) -> Result<Address, String> {
        if let Some(address) = Self::parse_term(path)? {
            return Ok(address);
        }
        let Some(key) = key_at(path) else {
            let table = path.rsplit_once('.').map_or("", |(t, _)| t);
            let numbers = number_keys(table);
            if numbers.is_empty() {
                let tables: Vec<&str> = tables().into_iter().filter(|t| !number_keys(t).is_empty() && *t != "safety" && *t != "montecarlo").collect();
                return Err(format!(
                    "unknown key; allowed are keys of {}, or a signal term's number such as disturbance.tau_f[0].amplitude",
                    tables.join(", ")
                ));
            }
            return Err(format!("unknown key; the numbers of {} are {}", if table.is_empty() { "the top level" } else { table }, numbers.join(", ")));
        };
        if GRID_KEYS.contains(&key.path) {
            return Err("the time grid and backend are shared by the runs of an override batch; pass a list of scenarios to vary them".into());
        }
        if !matches!(key.kind, Kind::Float | Kind::Int) {
            return Err(format!("{} is a {}, not a number; pass a list of scenarios to vary it", key.path, key.kind.name()));
        }
        if !key.overridable() {
            return Err(format!("unknown key; {} is not read by a simulation run", key.path));
        }
        Ok(Address::Key(key))
    }

    fn parse_term(path: &str) -> Result<Option<Address>, String> {
        for signal in KEYS.iter().filter(|k| k.kind == Kind::Signal) {
            let Some(rest) = path.strip_prefix(signal.path) else { continue };
            let (index, name) = if let Some(rest) = rest.strip_prefix('[') {
                let Some((digits, name)) = rest.split_once("].") else { continue };
                let Ok(index) = digits.parse::<usize>() else { continue };
                (index, name)
            } else if let Some(name) = rest.strip_prefix('.') {
                (0, name)
            } else {
                continue;
            };
            let numbers: Vec<&str> = TERM_KEYS.iter().filter(|t| t.field.is_some()).map(|t| t.name).collect();
            let Some(term_key) = TERM_KEYS.iter().find(|t| t.name == name && t.field.is_some()) else {
                return Err(format!("a signal term's numbers are {}", numbers.join(", ")));
            };
            return Ok(Some(Address::Term { signal, index, term_key }));
        }
        Ok(None)
    }

    /// The key's path (a term's: its signal's path).
    pub fn path(&self) -> &'static str {
        match self {
            Address::Key(k) => k.path,
            Address::Term { signal, .. } => signal.path,
        }
    }

    /// The allowed values.
    pub fn rule(&self) -> Rule {
        match self {
            Address::Key(k) => k.rule,
            Address::Term { term_key, .. } => term_key.rule,
        }
    }

    /// Whether the value is an integer.
    pub fn is_int(&self) -> bool {
        matches!(self, Address::Key(k) if k.kind == Kind::Int)
    }

    /// Why `spec` does not read this number (a block switched off, the other law, a missing
    /// term), or None when it does: varying it would change nothing, so it is refused.
    pub fn unused(&self, spec: &ScenarioSpec) -> Option<String> {
        match *self {
            Address::Term { signal, index, .. } => {
                let n = spec.signal(signal.path).terms().len();
                (index >= n).then(|| {
                    format!("{} has {n} term(s); term {index} does not exist (allowed indices 0 ..= {})", signal.path, n as i64 - 1)
                })
            }
            Address::Key(key) => spec.unused(key),
        }
    }

    /// Sets the number `x` in `spec` after checking it against the key's rule (an integer key
    /// takes integral values only). The error is `= value: allowed values are ...`, to follow
    /// the caller's name of the value.
    pub fn set(&self, spec: &mut ScenarioSpec, x: f64) -> Result<(), String> {
        let rule = self.rule();
        // A batch carries its values as f64, exact for integers below 2^53 only.
        if self.is_int() && x.abs() >= 9_007_199_254_740_992.0 && rule.allows_number(x) {
            return Err(format!("= {}: allowed values in a batch are integers 0 ..= 2^53 - 1", x as i64));
        }
        if !rule.allows_number(x) {
            let shown = if self.is_int() && x.fract() == 0.0 && x.is_finite() { format!("{}", x as i64) } else { py_float(x) };
            return Err(format!("= {shown}: allowed values are {}", rule.allowed()));
        }
        match *self {
            Address::Key(key) => spec.set_number(key, Some(x)),
            Address::Term { signal, index, term_key } => return spec.set_term(signal.path, index, term_key, x),
        }
        Ok(())
    }
}

/// The number keys of a table.
fn number_keys(table: &str) -> Vec<&'static str> {
    KEYS.iter().filter(|k| k.table() == table && matches!(k.kind, Kind::Float | Kind::Int)).map(|k| k.name()).collect()
}

/// The parts of a [`RunSpec`] that a controller alone needs: its configuration and the checks
/// of the fault-safe step (the C ABI and `flexjoint.Controller`).
pub fn controller_parts(spec: &ScenarioSpec) -> (ControllerConfig, GuardParams) {
    let run = spec.run_spec();
    (run.controller, spec.guard_params())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_writes_numbers_so() {
        for (x, text) in [(3.0, "3.0"), (-1.0, "-1.0"), (2.5, "2.5"), (1e-4, "0.0001"), (1e-5, "1e-05"), (1e16, "1e+16"), (f64::NAN, "nan")] {
            assert_eq!(py_float(x), text);
        }
    }

    #[test]
    fn every_key_sets_its_default_and_tables_are_ordered() {
        let spec = ScenarioSpec::default();
        assert_eq!(spec.plant, PlantParams::PAPER);
        assert_eq!(tables()[..4], ["", "plant", "model", "sim"]);
        assert_eq!(names_in("controller"), ["B0", "gravity_ff", "link", "dob", "idapbc", "ismc"]);
    }

    #[test]
    fn the_defaults_are_the_papers_proposed_controller() {
        let spec = ScenarioSpec::default();
        assert_eq!(spec.controller_config(), ControllerConfig::paper_proposed(1e-4));
        assert_eq!(spec.guard_params(), GuardParams::DEFAULT);
        let run = spec.run_spec();
        assert_eq!((run.plant, run.sim.steps, run.window_start, run.friction), (PlantParams::PAPER, 100_000, 2.0, None));
    }

    #[test]
    fn a_model_key_set_keeps_its_value_when_the_plant_changes() {
        let mut spec = ScenarioSpec::default();
        let (plant_k, model_k) = (key_at("plant.K").unwrap(), key_at("model.K").unwrap());
        spec.set_number(model_k, Some(90.0));
        spec.set_number(plant_k, Some(150.0));
        assert_eq!((spec.model().k, spec.model().d, spec.run_spec().plant.k), (90.0, PlantParams::PAPER.d, 150.0));
        spec.set_number(model_k, None);
        assert_eq!(spec.model().k, 150.0, "an unset model key follows the plant");
        spec.set_number(key_at("mismatch.K").unwrap(), Some(1.2));
        assert_eq!((spec.model().k, spec.run_spec().plant.k), (150.0, 150.0 * 1.2));
    }
}
