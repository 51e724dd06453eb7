//! The one reader of a scenario file: nested tables (a TOML table for the C ABI, a dict for
//! Python, both through [`Tree`]) -> a checked [`ScenarioSpec`]. Unknown keys, wrong types and
//! values outside a key's rule are errors naming the key; keys left out take their defaults.

use super::spec::{level_signal, signal_of};
use super::{names_in, py_float, tables, Kind, Key, Rule, ScenarioSpec, Set, KEYS, LAW_KEYS, TERM_KEYS, TERM_KIND_VALUES};
use crate::signal::{Term, TermKind, MAX_TERMS};

/// A value of a scenario file, as the binding found it.
pub enum Value<T> {
    Table(T),
    Float(f64),
    Int(i64),
    /// An integer too large for i64, as written.
    Huge(String),
    Bool(bool),
    Str(String),
    List(Vec<Node<T>>),
    /// Anything else (None, a date, an object).
    Other,
}

/// A value and how the binding describes it in a message (`str 'paper'`, `float 2.5`): the
/// words of the user's language, Python's or TOML's.
pub struct Node<T> {
    pub value: Value<T>,
    pub what: String,
}

/// A table of a scenario file.
pub trait Tree: Sized {
    /// Its keys, in order.
    fn keys(&self) -> Vec<String>;
    /// The value at `key`, or None when the key is absent.
    fn get(&self, key: &str) -> Option<Node<Self>>;
}

/// Reads a whole scenario: every key checked, every key left out at its default, the checks
/// between keys made ([`ScenarioSpec::check`]).
pub fn read<T: Tree>(root: T) -> Result<ScenarioSpec, String> {
    let mut found: Vec<(&'static str, T)> = Vec::new();
    walk(root, "", &mut found)?;
    let table = |path: &str| found.iter().find(|(p, _)| *p == path).map(|(_, t)| t);
    if let Some(idapbc) = table("controller.idapbc") {
        check_law_keys(idapbc)?;
    }
    let mut spec = ScenarioSpec::default();
    for key in KEYS.iter() {
        if let Some(node) = table(key.table()).and_then(|t| t.get(key.name())) {
            set(&mut spec, key, node)?;
        }
    }
    spec.check()?;
    Ok(spec)
}

/// Collects the tables under `path`, refusing unknown keys and values where a table belongs.
fn walk<T: Tree>(node: T, path: &'static str, found: &mut Vec<(&'static str, T)>) -> Result<(), String> {
    let names = names_in(path);
    // Sorted: the first of several bad keys is the same whatever order the binding keeps.
    let mut keys = node.keys();
    keys.sort();
    for name in keys {
        let at = if path.is_empty() { name.clone() } else { format!("{path}.{name}") };
        let Some(sub) = tables().into_iter().find(|t| *t == at) else {
            if !names.contains(&name.as_str()) {
                return Err(format!("{at}: unknown key; allowed keys here are {}", names.join(", ")));
            }
            continue;
        };
        let child = node.get(&name).expect("a key of the table");
        match child.value {
            Value::Table(t) => walk(t, sub, found)?,
            _ => return Err(format!("{at}: expected a table (keys {}), got {}", names_in(sub).join(", "), child.what)),
        }
    }
    found.push((path, node));
    Ok(())
}

/// A scenario gives the gains of its motor law only.
fn check_law_keys<T: Tree>(idapbc: &T) -> Result<(), String> {
    let law = match idapbc.get("law").map(|n| n.value) {
        None => "paper".to_string(),
        Some(Value::Str(law)) => law,
        Some(_) => return Ok(()), // a law of the wrong type is reported with the key
    };
    let Some((_, gains)) = LAW_KEYS.iter().find(|(name, _)| *name == law) else { return Ok(()) };
    // In the schema's order, not the file's: a dict and a TOML table order their keys apart.
    let given = idapbc.keys();
    let other = LAW_KEYS.iter().flat_map(|(_, g)| g.iter()).find(|g| given.iter().any(|k| k == *g) && !gains.contains(g));
    if let Some(other) = other {
        return Err(format!("controller.idapbc.{other}: not a gain of law '{law}'; its gains are {}", gains.join(", ")));
    }
    Ok(())
}

/// A number given for a float key (an integer is a number too).
fn number<T>(node: &Node<T>) -> Option<f64> {
    match node.value {
        Value::Float(x) => Some(x),
        Value::Int(i) => Some(i as f64),
        _ => None,
    }
}

fn refused(path: &str, shown: &str, rule: &Rule) -> String {
    format!("{path} = {shown}: allowed values are {}", rule.allowed())
}

/// Checks `node` against `key` and sets it.
fn set<T: Tree>(spec: &mut ScenarioSpec, key: &Key, node: Node<T>) -> Result<(), String> {
    let (path, rule) = (key.path, &key.rule);
    let wrong = |node: &Node<T>| format!("{path}: expected {}, got {}", key.kind.name(), node.what);
    match key.kind {
        Kind::Float => {
            let x = number(&node).ok_or_else(|| wrong(&node))?;
            if !rule.allows_number(x) {
                return Err(refused(path, &py_float(x), rule));
            }
            spec.set_number(key, Some(x));
        }
        Kind::Int => {
            let i = match &node.value {
                Value::Int(i) => *i,
                Value::Huge(text) => return Err(refused(path, text, rule)),
                _ => return Err(wrong(&node)),
            };
            if !rule.allows_int(i) {
                return Err(refused(path, &i.to_string(), rule));
            }
            if let Set::Int(f) = key.set {
                f(spec, i); // an i64 as it is: a seed above 2^53 is not an f64
            }
        }
        Kind::Bool => {
            let Value::Bool(b) = node.value else { return Err(wrong(&node)) };
            if let Set::Bool(f) = key.set {
                f(spec, b);
            }
        }
        Kind::Str => {
            let Value::Str(s) = &node.value else { return Err(wrong(&node)) };
            if let Rule::Choice(_) = rule {
                let i = rule.choice(s).ok_or_else(|| refused(path, &format!("'{s}'"), rule))?;
                if let Set::Choice(f) = key.set {
                    f(spec, i);
                }
            }
        }
        Kind::Signal => {
            if let Set::Signal(f) = key.set {
                *f(spec) = read_signal(path, node)?;
            }
        }
        Kind::Vary => {} // read by the Python front end (flexjoint.scenario)
    }
    Ok(())
}

/// A signal: a number (a step at 0 for the reference, a constant otherwise) or a list of terms.
fn read_signal<T: Tree>(path: &'static str, node: Node<T>) -> Result<crate::signal::Signal, String> {
    if let Some(x) = number(&node) {
        if !x.is_finite() {
            return Err(refused(path, &py_float(x), &Rule::Finite));
        }
        return Ok(level_signal(path, x));
    }
    let Value::List(items) = node.value else {
        return Err(format!("{path}: expected a number or a list of terms, got {}", node.what));
    };
    if items.len() > MAX_TERMS {
        return Err(format!("{path}: {} terms; allowed: at most {MAX_TERMS}", items.len()));
    }
    let mut terms = Vec::with_capacity(items.len());
    for (i, item) in items.into_iter().enumerate() {
        let Value::Table(t) = item.value else {
            return Err(format!("{path}[{i}]: expected a table like {{kind = \"sine\", amplitude = 1, omega = 5}}"));
        };
        terms.push(read_term(&format!("{path}[{i}]"), &t)?);
    }
    signal_of(path, &terms)
}

/// One term of a signal, at `at` (`disturbance.tau_f[0]`).
fn read_term<T: Tree>(at: &str, table: &T) -> Result<Term, String> {
    let names: Vec<&str> = TERM_KEYS.iter().map(|k| k.name).collect();
    let mut keys = table.keys();
    keys.sort();
    if let Some(unknown) = keys.into_iter().find(|k| !names.contains(&k.as_str())) {
        return Err(format!("{at}.{unknown}: unknown key; allowed keys are {}", names.join(", ")));
    }
    let kind = match table.get("kind") {
        None => return Err(format!("{at}.kind: missing ({})", TERM_KEYS[0].rule.allowed())),
        Some(Node { value: Value::Str(s), .. }) => {
            let i = TERM_KEYS[0].rule.choice(&s).ok_or_else(|| refused(&format!("{at}.kind"), &format!("'{s}'"), &TERM_KEYS[0].rule))?;
            TERM_KIND_VALUES[i]
        }
        Some(node) => return Err(format!("{at}.kind: expected str, got {}", node.what)),
    };
    let mut term = Term { kind, ..Term::ZERO };
    for key in &TERM_KEYS[1..] {
        let where_ = format!("{at}.{}", key.name);
        let Some(node) = table.get(key.name) else {
            if key.default == super::Default::Required {
                return Err(format!("{where_}: missing ({})", key.rule.allowed()));
            }
            if key.name == "omega" && kind == TermKind::Sine {
                return Err(format!("{where_}: missing (a sine needs its angular frequency [rad/s])"));
            }
            continue;
        };
        let x = number(&node).ok_or_else(|| format!("{where_}: expected float, got {}", node.what))?;
        if !key.rule.allows_number(x) {
            return Err(refused(&where_, &py_float(x), &key.rule));
        }
        if let Some(field) = key.field {
            *field(&mut term) = x;
        }
    }
    Ok(term)
}
