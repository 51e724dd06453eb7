//! The robot of an n-joint scenario: `[robot]` (gravity) and the `[[joints]]` tables, base to
//! tip, each a joint with the link it moves (URDF's description, `chain::JointSpec`) and its
//! transmission (K, D, B). A joint table may also hold tables of the shared scenario keys that
//! apply to that joint only (`[joints.reference]`, `[joints.controller.dob]`, ...); those are
//! read by `super::joints`, not here.

use super::read::{Node, Tree, Value};
use super::{py_float, Rule};
use crate::chain::plant::Transmission;
use crate::chain::{Chain, JointSpec, MAX_JOINTS};

/// The numbers of a joint table: name, length (1: a number, else a list), rule, default (None:
/// required) and doc.
pub struct JointKey {
    pub name: &'static str,
    pub len: usize,
    pub rule: Rule,
    pub default: Option<&'static [f64]>,
    pub doc: &'static str,
}

/// The keys of a `[[joints]]` table besides its tables of shared keys.
pub static JOINT_KEYS: &[JointKey] = &[
    JointKey { name: "origin_xyz", len: 3, rule: Rule::Finite, default: Some(&[0.0; 3]), doc: "origin of the joint's frame in the previous joint's frame (the base frame for the first) [m]" },
    JointKey { name: "origin_rpy", len: 3, rule: Rule::Finite, default: Some(&[0.0; 3]), doc: "orientation of the joint's frame in the previous one, R = Rz(yaw) Ry(pitch) Rx(roll) [rad]" },
    JointKey { name: "axis", len: 3, rule: Rule::Finite, default: Some(&[0.0, 0.0, 1.0]), doc: "axis of rotation in the joint's frame (normalised; length > 0)" },
    JointKey { name: "mass", len: 1, rule: Rule::Positive, default: None, doc: "mass of the link the joint moves [kg]" },
    JointKey { name: "com", len: 3, rule: Rule::Finite, default: Some(&[0.0; 3]), doc: "the link's centre of mass in the joint's frame [m]" },
    JointKey { name: "inertia", len: 6, rule: Rule::Finite, default: None, doc: "the link's inertia about its centre of mass, axes of the joint's frame: ixx, iyy, izz, ixy, ixz, iyz [kg m^2] (positive definite)" },
    JointKey { name: "K", len: 1, rule: Rule::Positive, default: None, doc: "joint stiffness [N m/rad]" },
    JointKey { name: "D", len: 1, rule: Rule::NonNegative, default: Some(&[0.0]), doc: "joint damping [N m s/rad]" },
    JointKey { name: "B", len: 1, rule: Rule::Positive, default: None, doc: "motor inertia reflected to the link side [kg m^2]" },
];

/// Gravity when `[robot]` does not set it [m/s^2].
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// A number of a joint table, checked against its rule.
fn number<T>(node: &Node<T>, path: &str, rule: &Rule) -> Result<f64, String> {
    let x = match node.value {
        Value::Float(x) => x,
        Value::Int(i) => i as f64,
        _ => return Err(format!("{path}: expected a number, got {}", node.what)),
    };
    if !rule.allows_number(x) {
        return Err(format!("{path} = {}: allowed values are {}", py_float(x), rule.allowed()));
    }
    Ok(x)
}

/// The key's value in `table` (its default if left out): `len` numbers.
fn numbers<T: Tree>(table: &T, at: &str, key: &JointKey) -> Result<Vec<f64>, String> {
    let path = format!("{at}.{}", key.name);
    let Some(node) = table.get(key.name) else {
        return key.default.map(<[f64]>::to_vec).ok_or_else(|| format!("{path}: missing; {}", key.doc));
    };
    if key.len == 1 {
        return Ok(vec![number(&node, &path, &key.rule)?]);
    }
    match &node.value {
        Value::List(items) if items.len() == key.len => {
            items.iter().enumerate().map(|(i, item)| number(item, &format!("{path}[{i}]"), &key.rule)).collect()
        }
        _ => Err(format!("{path}: expected a list of {} numbers, got {}", key.len, node.what)),
    }
}

/// The list of joint tables, 1 ..= MAX_JOINTS of them.
pub fn joint_tables<T: Tree>(joints: Node<T>) -> Result<Vec<T>, String> {
    let Value::List(items) = joints.value else {
        return Err(format!("joints: expected a list of tables ([[joints]]), got {}", joints.what));
    };
    if items.is_empty() || items.len() > MAX_JOINTS {
        return Err(format!("joints: {} joints; allowed are 1 ..= {MAX_JOINTS}", items.len()));
    }
    items
        .into_iter()
        .enumerate()
        .map(|(i, item)| match item.value {
            Value::Table(t) => Ok(t),
            _ => Err(format!("joints[{i}]: expected a table, got {}", item.what)),
        })
        .collect()
}

/// Gravity of `[robot]` (its only key), or the default.
pub fn gravity<T: Tree>(robot: Option<T>) -> Result<[f64; 3], String> {
    let Some(robot) = robot else { return Ok(DEFAULT_GRAVITY) };
    if let Some(bad) = robot.keys().into_iter().find(|k| k != "gravity") {
        return Err(format!("robot.{bad}: unknown key; allowed keys here are gravity"));
    }
    gravity_of(robot.get("gravity"), "robot.gravity")
}

/// A gravity vector at `path`, or the default if there is none [m/s^2].
pub fn gravity_of<T>(node: Option<Node<T>>, path: &str) -> Result<[f64; 3], String> {
    let Some(node) = node else { return Ok(DEFAULT_GRAVITY) };
    match &node.value {
        Value::List(items) if items.len() == 3 => {
            let g: Result<Vec<f64>, String> = items.iter().enumerate().map(|(i, item)| number(item, &format!("{path}[{i}]"), &Rule::Finite)).collect();
            g.map(|g| [g[0], g[1], g[2]])
        }
        _ => Err(format!("{path}: expected a list of 3 numbers, got {}", node.what)),
    }
}

/// The chain of the joint tables (their links; transmissions and other keys are not read).
pub fn chain<T: Tree>(tables: &[T], gravity: [f64; 3]) -> Result<Chain, String> {
    let mut specs = Vec::with_capacity(tables.len());
    for (i, table) in tables.iter().enumerate() {
        let at = format!("joints[{i}]");
        let value = |name: &str| numbers(table, &at, JOINT_KEYS.iter().find(|k| k.name == name).expect("a joint key"));
        let three = |name: &str| value(name).map(|v| [v[0], v[1], v[2]]);
        let inertia = value("inertia")?;
        specs.push(JointSpec {
            origin_xyz: three("origin_xyz")?,
            origin_rpy: three("origin_rpy")?,
            axis: three("axis")?,
            mass: value("mass")?[0],
            com: three("com")?,
            inertia: core::array::from_fn(|k| inertia[k]),
        });
    }
    Chain::new(&specs, gravity).map_err(|e| format!("joints[{}].{} = {}: allowed values are {}", e.joint, e.error.field, py_float(e.error.value), e.error.allowed))
}

/// Each joint's transmission (K, D, B).
pub fn transmissions<T: Tree>(tables: &[T]) -> Result<Vec<Transmission>, String> {
    tables
        .iter()
        .enumerate()
        .map(|(i, table)| {
            let at = format!("joints[{i}]");
            let value = |name: &str| numbers(table, &at, JOINT_KEYS.iter().find(|k| k.name == name).expect("a joint key")).map(|v| v[0]);
            Ok(Transmission { k: value("K")?, d: value("D")?, b: value("B")? })
        })
        .collect()
}
