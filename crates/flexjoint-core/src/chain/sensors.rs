//! What a chain's controllers measure: each joint through its own sensor (T-eqs. 40-42:
//! delay, encoder quantisation, noise), joint by joint on the lanes of the chain's state.
//!
//! Joints share the scenario's `[sensor]` unless a joint's table overrides it; so that their
//! noise is not one sequence repeated on every joint, joint i's generator is seeded with the
//! seed s of its table as s XOR (i * 0x9E3779B97F4A7C15) (the golden-ratio increment of
//! splitmix64): joint 0's is s itself, as a one-link run's.

use super::closed_loop::JointLanes;
use super::MAX_JOINTS;
use crate::error::ConfigError;
use crate::lane::Lane;
use crate::plant::States;
use crate::sensor::{Sense, Sensor, SensorParams};

/// The seed of joint `joint`'s noise from the seed of its table (module docs).
pub fn joint_seed(seed: u64, joint: usize) -> u64 {
    seed ^ (joint as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// One sensor per joint (None: the joint measures its state exactly).
#[derive(Debug, Clone)]
pub struct JointSensors {
    sensors: [Option<Sensor>; MAX_JOINTS],
}

impl JointSensors {
    /// Each joint's sensor from its parameters (None: exact), its seed made the joint's
    /// ([`joint_seed`]). Errors name the field.
    pub fn new(params: &[Option<SensorParams>]) -> Result<Self, ConfigError> {
        let mut sensors: [Option<Sensor>; MAX_JOINTS] = Default::default();
        for (joint, (slot, p)) in sensors.iter_mut().zip(params).enumerate() {
            if let Some(p) = p {
                *slot = Some(Sensor::new(SensorParams { seed: joint_seed(p.seed, joint), ..*p })?);
            }
        }
        Ok(JointSensors { sensors })
    }

    /// True when no joint has a sensor (the loop then measures exactly).
    pub fn is_ideal(&self) -> bool {
        self.sensors.iter().all(Option::is_none)
    }
}

impl Sense<JointLanes> for JointSensors {
    /// Joint i's lanes of x through joint i's sensor; the others as they are.
    fn measure(&mut self, x: &States<JointLanes>) -> States<JointLanes> {
        let mut y = *x;
        for (joint, sensor) in self.sensors.iter_mut().enumerate() {
            if let Some(sensor) = sensor {
                let measured = sensor.measure(&x.map(|v| v.lane(joint)));
                for (signal, value) in y.iter_mut().zip(measured) {
                    signal.0[joint] = value;
                }
            }
        }
        y
    }
}
