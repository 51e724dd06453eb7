//! A scenario TOML file -> the controller's [`ControllerConfig`] and the fault-safe step's
//! [`GuardParams`], read by the core's one reader of scenarios (`flexjoint_core::schema::read`),
//! the one the Python package uses: the same keys, defaults, allowed values and messages.

use flexjoint_core::chain::controller::ChainController;
use flexjoint_core::schema::joints::read_chain;
use flexjoint_core::schema::{self, Node, Tree, Value};
use flexjoint_core::{ControllerConfig, GuardParams};
use toml::{Table, Value as Toml};

/// A TOML table as a table of the scenario reader.
#[derive(Clone, Copy)]
pub struct TomlView<'a>(pub &'a Table);

/// A TOML value as the reader sees it; messages describe it with TOML's type names.
fn node(value: &Toml) -> Node<TomlView<'_>> {
    let what = match value {
        Toml::String(s) => format!("string {s:?}"),
        Toml::Float(x) => format!("float {}", schema::py_float(*x)),
        Toml::Integer(i) => format!("integer {i}"),
        Toml::Boolean(b) => format!("boolean {b}"),
        other => other.type_str().to_string(),
    };
    let value = match value {
        Toml::Table(t) => Value::Table(TomlView(t)),
        Toml::Float(x) => Value::Float(*x),
        Toml::Integer(i) => Value::Int(*i),
        Toml::Boolean(b) => Value::Bool(*b),
        Toml::String(s) => Value::Str(s.clone()),
        Toml::Array(items) => Value::List(items.iter().map(node).collect()),
        Toml::Datetime(_) => Value::Other,
    };
    Node { value, what }
}

impl<'a> Tree for TomlView<'a> {
    fn keys(&self) -> Vec<String> {
        self.0.keys().cloned().collect()
    }
    fn get(&self, key: &str) -> Option<Node<Self>> {
        self.0.get(key).map(node)
    }
}

/// The controller configuration and the fault-safe step's checks of a scenario given as TOML
/// text; the error names the key.
pub fn controller_config(text: &str) -> Result<(ControllerConfig, GuardParams), String> {
    let file: Table = text.parse().map_err(|e: toml::de::Error| format!("scenario TOML: {}", e.message()))?;
    let spec = schema::read(TomlView(&file))?;
    Ok(schema::controller_parts(&spec))
}

/// The per-step controller of a robot (a scenario with `[robot]` and `[[joints]]`) given as TOML
/// text, read by the core's chain reader; the error names the key and the joint.
pub fn chain_controller(text: &str) -> Result<ChainController, String> {
    let file: Table = text.parse().map_err(|e: toml::de::Error| format!("scenario TOML: {}", e.message()))?;
    let scenario = read_chain(&TomlView(&file))?;
    scenario.controller().map_err(|e| e.to_string())
}
