//! Batch overrides: a base scenario with some of its numbers set per run ([`Overrides`]). A
//! number is addressed by its scenario path and set through the scenario schema
//! ([`crate::schema::Address`]), so an override accepts and refuses what a scenario file and
//! `Scenario.with_values` do, with the same messages.

use crate::error::ConfigError;
use crate::run_spec::{RunSource, RunSpec};
use crate::schema::ScenarioSpec;

/// A number of a scenario that the runs of a batch may vary (`plant.K`,
/// `controller.dob.cutoff`, `disturbance.tau_f[0].amplitude`): a schema address.
pub use crate::schema::Address as Param;

/// `base` with `params[j]` set to `values[j]`, checked (each value against its key's rule,
/// then the checks between keys). The error names the parameter that failed (its index) or,
/// for a check between keys, none.
pub fn overridden(base: &ScenarioSpec, params: &[Param], values: &[f64]) -> Result<ScenarioSpec, (Option<usize>, String)> {
    let mut spec = *base;
    for (j, (param, &x)) in params.iter().zip(values).enumerate() {
        param.set(&mut spec, x).map_err(|e| (Some(j), e))?;
    }
    spec.check().map_err(|e| (None, e))?;
    Ok(spec)
}

/// A base scenario with some numbers overridden per run: `columns[j][i]` is the value of
/// `params[j]` in run `i`. The base's model should be frozen ([`ScenarioSpec::freeze_model`])
/// when an override of `plant.*` is to change the true plant only.
#[derive(Debug, Clone)]
pub struct Overrides<'a> {
    pub base: ScenarioSpec,
    pub params: &'a [Param],
    pub columns: &'a [&'a [f64]],
}

impl Overrides<'_> {
    /// The scenario of run `index`, or the message of the value it refuses.
    pub fn scenario(&self, index: usize) -> Result<ScenarioSpec, (Option<usize>, String)> {
        let values: Vec<f64> = self.columns.iter().map(|c| c[index]).collect();
        overridden(&self.base, self.params, &values)
    }
}

impl RunSource for Overrides<'_> {
    fn len(&self) -> usize {
        self.columns.first().map_or(1, |c| c.len())
    }
    /// The run's spec; a refused value is reported with its key and value (the message itself
    /// comes from [`Overrides::scenario`]).
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        self.scenario(index).map(|s| s.run_spec()).map_err(|(j, _)| match j {
            Some(j) => ConfigError { field: self.params[j].path(), value: self.columns[j][index], allowed: self.params[j].rule().allowed_static() },
            None => ConfigError { field: "scenario", value: f64::NAN, allowed: "keys that agree (ScenarioSpec::check)" },
        })
    }
}

impl core::fmt::Debug for Param {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Param({})", self.path())
    }
}
