//! flexjoint-core: the per-step engine of flexjoint.
//!
//! A one-link flexible-joint robot (paper eq. 1) under the composite controller of the paper —
//! backstepping disturbance observer (DOB) on the link side, IDA-PBC on the motor side, integral
//! sliding mode control (ISMC) around it — run as a sampled-data loop: controller at `Ts` with a
//! zero-order hold on the motor torque, plant integrated by fixed-step RK4.
//!
//! Parameters are immutable typed structs, checked once at construction; every per-step function
//! takes `&self` parameters and `&mut` state and never allocates. SI units throughout.
//! Equation numbers refer to the paper unless prefixed `T` (`docs/theory.md`).
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "std")]
pub mod batch;
pub mod chain;
pub mod control;
pub mod disturbance;
pub mod error;
pub mod filter;
pub mod friction;
pub mod integrate;
pub mod lane;
pub mod math;
pub mod metrics;
pub mod plant;
pub mod run_spec;
#[cfg(feature = "std")]
pub mod schema;
pub mod sensor;
pub mod signal;
pub mod sim;
#[cfg(feature = "std")]
pub mod trajectory;

pub use control::{
    Controller, ControllerConfig, ControlOutput, FaultPolicy, FaultStatus, GuardParams, GuardedController, GuardedOutput, Measurement,
};
pub use error::ConfigError;
pub use metrics::{Metrics, MetricsSummary};
pub use plant::{PlantParams, State};
pub use signal::{Signal, Term, TermKind};
pub use sim::{run, Divergence, Recorder, SimConfig, SimOutcome, Sample, Disturbances};
