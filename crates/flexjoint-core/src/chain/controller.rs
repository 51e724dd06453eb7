//! The fault-safe per-step controller of a robot with n joints, for a loop on hardware or in
//! another simulator: one [`GuardedController`] per joint (the composite controller with that
//! joint's gains and nominal model, T-eqs. 69-71: the diagonal gain matrices of the vector
//! form), stepped together. The simulated chain ([`super::closed_loop`]) computes the same
//! torques from the same measurements.
//!
//! The joints are coupled through the links, so a fault is the robot's: the first joint whose
//! input is bad (a time that does not advance by Ts, a measurement not finite or beyond
//! `[safety]`) stops every joint before any steps, and all return their fault policy's torque
//! until [`ChainController::reset`]. A bad signal found while stepping joint i (which rolls
//! joint i back) leaves the joints before it with this period's good torque; from the next
//! step on, every joint returns its policy's torque.

use super::MAX_JOINTS;
use crate::control::guard::{FaultStatus, GuardParams, GuardedController, GuardedOutput};
use crate::control::{ControlOutput, ControllerConfig, Measurement};
use crate::error::ConfigError;

use super::ChainError;

/// The robot's latched fault: the joint that found it and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RobotFault {
    pub joint: usize,
    pub cause: FaultStatus,
}

/// One guarded controller per joint, stepped as one (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainController {
    joints: [GuardedController; MAX_JOINTS],
    n: usize,
    ts: f64,
    fault: Option<RobotFault>,
}

/// The output of a joint before its first step: zeros, status ok.
pub const NO_OUTPUT: GuardedOutput = GuardedOutput { out: ControlOutput { q_d: 0.0, th_d: 0.0, tau: 0.0, u0: 0.0, u_d: 0.0, tau_m: 0.0, sigma: 0.0, dhat: 0.0 }, status: FaultStatus::Ok };

impl ChainController {
    /// One controller per joint from its configuration and checks (all with one Ts); 1 to
    /// [`MAX_JOINTS`] joints. Errors name the joint.
    pub fn new(joints: &[(ControllerConfig, GuardParams)]) -> Result<Self, ChainError> {
        let n = joints.len();
        let Some((first, _)) = joints.first().filter(|_| n <= MAX_JOINTS) else {
            return Err(ChainError { joint: 0, error: ConfigError { field: "len", value: n as f64, allowed: "1 ..= 8 joints" } });
        };
        let mut built = [None; MAX_JOINTS];
        for (i, (config, guard)) in joints.iter().enumerate() {
            let at = |error| ChainError { joint: i, error };
            if config.ts != first.ts {
                return Err(at(ConfigError { field: "sim.Ts", value: config.ts, allowed: "the Ts of joints[0]: the joints share [sim]" }));
            }
            built[i] = Some(GuardedController::new(config, guard).map_err(at)?);
        }
        let last = built[n - 1].expect("built");
        Ok(ChainController { joints: built.map(|c| c.unwrap_or(last)), n, ts: first.ts, fault: None })
    }

    /// Number of joints.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Sample period [s].
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// The controller of one joint (its block states and designed filters).
    pub fn joint(&self, i: usize) -> &GuardedController {
        &self.joints[i]
    }

    /// The latched fault, if any: the joint that found it and its cause (never `Latched`).
    pub fn fault(&self) -> Option<RobotFault> {
        self.fault
    }

    /// Every joint back to its initial state with no fault; the next step is t0.
    pub fn reset(&mut self) {
        self.joints.iter_mut().for_each(GuardedController::reset);
        self.fault = None;
    }

    /// One control period at `t` for the joints' measurements `x` (one (q, q', th, th') per
    /// joint, `x.len() == n`) into `out` (`out.len() == n`). Returns the step's status: `Ok`,
    /// the cause of a fault this step found, or `Latched`. Every torque is finite and within
    /// its joint's limits. Allocation-free; never panics for `x` and `out` of length n.
    pub fn step(&mut self, t: f64, x: &[Measurement], out: &mut [GuardedOutput]) -> FaultStatus {
        assert!(x.len() == self.n && out.len() == self.n, "one measurement and one output per joint");
        let joints = &mut self.joints[..self.n];
        if self.fault.is_some() {
            for (joint, o) in joints.iter_mut().zip(out.iter_mut()) {
                *o = joint.step(t, &[0.0; 4]);
            }
            return FaultStatus::Latched;
        }
        let bad_input = joints.iter().zip(x).map(|(joint, x)| joint.check(t, x)).enumerate().find(|(_, s)| *s != FaultStatus::Ok);
        if let Some((joint, cause)) = bad_input {
            self.fault = Some(RobotFault { joint, cause });
            for (j, o) in joints.iter_mut().zip(out.iter_mut()) {
                *o = j.latch(cause);
            }
            return cause;
        }
        for i in 0..self.n {
            out[i] = joints[i].step(t, &x[i]);
            if out[i].status != FaultStatus::Ok {
                return self.bad_signal_at(i, out);
            }
        }
        FaultStatus::Ok
    }

    /// Joint `i` found a bad signal (and rolled back): the joints before it keep this period's
    /// torque and latch from the next step; those after it return the policy's torque now.
    #[cold]
    fn bad_signal_at(&mut self, i: usize, out: &mut [GuardedOutput]) -> FaultStatus {
        let cause = out[i].status;
        self.fault = Some(RobotFault { joint: i, cause });
        for joint in &mut self.joints[..i] {
            joint.latch_from_next(cause);
        }
        for (joint, o) in self.joints[i + 1..self.n].iter_mut().zip(&mut out[i + 1..]) {
            *o = joint.latch(cause);
        }
        cause
    }
}
