//! Everything one run needs, as one value ([`RunSpec`]), and where the runs of a batch come
//! from ([`RunSource`]). Usable without `std`: a controller on a microcontroller builds its
//! run from a `RunSpec` as a batch does.

use crate::control::{Controller, ControllerConfig};
use crate::error::ConfigError;
use crate::friction::Friction;
use crate::plant::{PlantParams, Prefix};
use crate::sensor::{Sensor, SensorParams};
use crate::sim::{Disturbances, SimConfig};

/// Everything one run needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSpec {
    /// The physical plant.
    pub plant: PlantParams,
    /// The controller (its `model` is the controller's nominal plant).
    pub controller: ControllerConfig,
    /// Time grid, initial state and divergence limit.
    pub sim: SimConfig,
    /// tau_f(t), tau_ext(t).
    pub disturbances: Disturbances,
    /// Start of the metrics window [s].
    pub window_start: f64,
    /// What the controller measures (T-eqs. 40-42); [`SensorParams::IDEAL`] for the paper's.
    pub sensor: SensorParams,
    /// Motor friction added to tau_f (T-eq. 43); None, or both coefficients 0, for none.
    pub friction: Option<Friction>,
}

impl RunSpec {
    /// Checks every part (the same checks the single run makes) and builds the controller.
    pub fn build(&self) -> Result<(PlantParams, Controller, SimConfig), ConfigError> {
        let plant = self.plant.validated(Prefix::Plant)?;
        let sim = self.sim.validated()?;
        crate::error::non_negative("sim.metrics_from", self.window_start)?;
        let controller = Controller::new(&self.controller)?;
        self.sensor_model()?;
        if let Some(f) = self.friction {
            Friction::new(f.viscous, f.coulomb, f.speed)?;
        }
        Ok((plant, controller, sim))
    }

    /// The sensor, or None when it is ideal (no noise, no quantisation, no delay).
    pub fn sensor_model(&self) -> Result<Option<Sensor>, ConfigError> {
        let p = &self.sensor;
        if p.noise_std == [0.0; 4] && p.counts_per_rev == 0 && p.delay == 0 {
            return Ok(None);
        }
        Sensor::new(*p).map(Some)
    }

    /// The friction, or None when both coefficients are 0.
    pub fn friction_model(&self) -> Option<Friction> {
        self.friction.filter(|f| f.viscous != 0.0 || f.coulomb != 0.0)
    }
}

/// Where batch runs come from: run `index` -> its spec. Must be deterministic.
pub trait RunSource: Sync {
    /// Number of runs.
    fn len(&self) -> usize;
    /// The spec of run `index` (0 <= index < len).
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError>;
    /// True when the batch has no runs.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl RunSource for [RunSpec] {
    fn len(&self) -> usize {
        <[RunSpec]>::len(self)
    }
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        Ok(self[index])
    }
}

#[cfg(feature = "std")]
impl RunSource for std::vec::Vec<RunSpec> {
    fn len(&self) -> usize {
        self.as_slice().len()
    }
    fn spec(&self, index: usize) -> Result<RunSpec, ConfigError> {
        Ok(self[index])
    }
}
