//! An n-joint scenario: `[robot]`, the `[[joints]]` tables (super::robot) and the shared tables
//! of a one-link scenario, which apply to every joint unless the joint's own table overrides
//! them (`[joints.reference]`, `[joints.controller.ismc]`, ...). Each joint is read as a
//! one-link scenario (the one reader, [`super::read`]) through an [`Overlay`] of its tables on
//! the shared ones, so that a joint's keys have the rules, defaults and messages of the
//! one-link keys; its errors name the joint (`joints[1].controller.dob.cutoff = -1.0: ...`).
//!
//! The joint's nominal plant, for its controller, is the link inertia it sees at the start,
//! M_ii(q(0)) (the diagonal of the chain's M at the initial configuration), no gravity (the DOB
//! takes gravity and the coupling to the other joints into its lumped disturbance, T-eq. 69),
//! and the joint's K, D and B; `model.*` keys override it.

use super::read::{read, Node, Tree, Value};
use super::robot::{self, JOINT_KEYS};
use crate::chain::controller::ChainController;
use crate::chain::crba::crba;
use crate::chain::plant::Transmission;
use crate::chain::{Chain, MAX_JOINTS};
use crate::control::ControllerModel;
use crate::disturbance::SharedSines;
use crate::plant::PlantParams;
use super::spec::ScenarioSpec;
use crate::control::guard::GuardParams;
use crate::run_spec::RunSpec;

/// Tables a scenario with joints may not have: the joints are its plant.
const NOT_WITH_JOINTS: &[&str] = &["plant", "mismatch"];
/// Tables of the shared keys a joint may not override: what the joints share.
const SHARED_ONLY: &[&str] = &["sim", "safety", "montecarlo"];

/// A chain scenario, read and checked.
#[derive(Debug, Clone)]
pub struct ChainScenario {
    pub chain: Chain,
    pub transmissions: Vec<Transmission>,
    /// Each joint's run: its controller (nominal model, gains, reference), disturbances,
    /// initial state and the shared grid.
    pub joints: Vec<RunSpec>,
    /// Each joint's checks and limits for its per-step controller (the shared `[safety]`, the
    /// joint's `actuator.tau_max`).
    pub guards: Vec<GuardParams>,
}

/// A table whose keys are `own`'s over `shared`'s: where both hold a table, the two tables
/// overlaid. At the root, the keys of a chain (`robot`, `joints`, a joint's own numbers) are
/// left out, so that what remains is a one-link scenario.
#[derive(Clone)]
pub struct Overlay<T> {
    shared: Option<T>,
    own: Option<T>,
    root: bool,
}

impl<T: Tree + Clone> Overlay<T> {
    /// The scenario of one joint: its table `own` over the scenario `shared`.
    pub fn joint(shared: &T, own: Option<&T>) -> Self {
        Overlay { shared: Some(shared.clone()), own: own.cloned(), root: true }
    }

    fn hidden(&self, key: &str) -> bool {
        self.root && (key == "robot" || key == "joints" || JOINT_KEYS.iter().any(|k| k.name == key))
    }
}

/// `node`'s value, its tables seen as overlays of nothing on `node`'s.
fn lift<T: Tree + Clone>(node: Node<T>, own: bool) -> Node<Overlay<T>> {
    let value = match node.value {
        Value::Table(t) => Value::Table(if own { Overlay { shared: None, own: Some(t), root: false } } else { Overlay { shared: Some(t), own: None, root: false } }),
        Value::List(items) => Value::List(items.into_iter().map(|item| lift(item, own)).collect()),
        Value::Float(x) => Value::Float(x),
        Value::Int(i) => Value::Int(i),
        Value::Huge(s) => Value::Huge(s),
        Value::Bool(b) => Value::Bool(b),
        Value::Str(s) => Value::Str(s),
        Value::Other => Value::Other,
    };
    Node { value, what: node.what }
}

impl<T: Tree + Clone> Tree for Overlay<T> {
    fn keys(&self) -> Vec<String> {
        let mut keys: Vec<String> = self.shared.iter().flat_map(Tree::keys).collect();
        for key in self.own.iter().flat_map(Tree::keys) {
            if !keys.contains(&key) {
                keys.push(key);
            }
        }
        keys.retain(|k| !self.hidden(k));
        keys
    }

    fn get(&self, key: &str) -> Option<Node<Self>> {
        if self.hidden(key) {
            return None;
        }
        let own = self.own.as_ref().and_then(|t| t.get(key));
        let shared = self.shared.as_ref().and_then(|t| t.get(key));
        match (own, shared) {
            (Some(Node { value: Value::Table(o), what }), Some(Node { value: Value::Table(s), .. })) => {
                Some(Node { value: Value::Table(Overlay { shared: Some(s), own: Some(o), root: false }), what })
            }
            (Some(o), _) => Some(lift(o, true)),
            (None, s) => s.map(|s| lift(s, false)),
        }
    }
}

/// A chain's controllers have no static gravity feed-forward: g(q_d)/K of one link is not the
/// chain's gravity, which the DOB takes into its lumped disturbance (T-eq. 69).
fn no_gravity_feed_forward(spec: &ScenarioSpec, at: &str) -> Result<(), String> {
    if spec.controller.gravity_ff {
        return Err(format!("{at}controller.gravity_ff = True: allowed is False for a chain (the DOB takes the chain's gravity into its lumped disturbance)"));
    }
    Ok(())
}

/// The joints' controllers and disturbances side by side need one composition: the blocks and
/// laws, the kinds of the reference's and the disturbances' terms of joint 0.
fn check_one_composition(specs: &[ScenarioSpec]) -> Result<(), String> {
    let shapes = |spec: &ScenarioSpec| {
        let controller = ControllerModel::new(&spec.run_spec().controller).map(|c| c.shape()).ok();
        (controller, SharedSines::new(&spec.disturbances).shape())
    };
    let first = shapes(&specs[0]);
    for (i, spec) in specs.iter().enumerate().skip(1) {
        let (controller, disturbances) = shapes(spec);
        if controller != first.0 {
            return Err(format!("joints[{i}].controller: its composition (blocks, laws, kinds of reference terms) differs from joints[0]'s; the joints of a chain share one"));
        }
        if disturbances != first.1 {
            return Err(format!("joints[{i}].disturbance: its kinds of terms differ from joints[0]'s; the joints of a chain share them (a term of amplitude 0 fills a gap)"));
        }
    }
    Ok(())
}

/// Reads a scenario with `[[joints]]`. Errors of a joint's own keys name the joint.
pub fn read_chain<T: Tree + Clone>(root: &T) -> Result<ChainScenario, String> {
    let joints = root.get("joints").ok_or("joints: missing; a chain scenario has [[joints]] tables")?;
    let tables = robot::joint_tables(joints)?;
    let robot_table = match root.get("robot").map(|n| (n.value, n.what)) {
        None => None,
        Some((Value::Table(t), _)) => Some(t),
        Some((_, what)) => return Err(format!("robot: expected a table (keys gravity), got {what}")),
    };
    let chain = robot::chain(&tables, robot::gravity(robot_table)?)?;
    let transmissions = robot::transmissions(&tables)?;
    for table in NOT_WITH_JOINTS {
        if root.get(table).is_some() {
            return Err(format!("{table}: not used with [[joints]]: each joint's table gives its link and its K, D and B"));
        }
    }
    for (i, t) in tables.iter().enumerate() {
        if let Some(table) = NOT_WITH_JOINTS.iter().chain(SHARED_ONLY).find(|name| t.get(name).is_some()) {
            return Err(format!("joints[{i}].{table}: not allowed in a joint's table; the joints share [{table}]"));
        }
    }
    // The shared tables alone first, so that their errors do not name a joint.
    no_gravity_feed_forward(&read(Overlay::joint(root, None))?, "")?;
    let mut specs = Vec::with_capacity(tables.len());
    for (i, t) in tables.iter().enumerate() {
        let spec = read(Overlay::joint(root, Some(t))).map_err(|e| format!("joints[{i}].{e}"))?;
        no_gravity_feed_forward(&spec, &format!("joints[{i}]."))?;
        specs.push(spec);
    }
    let mut q0 = [0.0; MAX_JOINTS];
    for (q, spec) in q0.iter_mut().zip(&specs) {
        *q = spec.sim.x0[0];
    }
    let m = crba(&chain, &q0);
    check_one_composition(&specs)?;
    let guards = specs.iter().map(ScenarioSpec::guard_params).collect();
    let joints = specs
        .iter_mut()
        .zip(&transmissions)
        .enumerate()
        .map(|(i, (spec, t))| {
            spec.plant = PlantParams { m: m[i][i], mgl: 0.0, k: t.k, d: t.d, b: t.b };
            spec.run_spec()
        })
        .collect();
    Ok(ChainScenario { chain, transmissions, joints, guards })
}

impl ChainScenario {
    /// The robot's per-step controller: each joint's controller behind its checks
    /// ([`ChainController`]), computing what the scenario's closed loop computes.
    pub fn controller(&self) -> Result<ChainController, crate::chain::ChainError> {
        let joints: Vec<_> = self.joints.iter().zip(&self.guards).map(|(spec, guard)| (spec.controller, *guard)).collect();
        ChainController::new(&joints)
    }
}
