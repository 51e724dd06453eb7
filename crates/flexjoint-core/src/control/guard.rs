//! The fault-safe per-step controller: a [`Controller`] behind checks of its inputs and outputs,
//! for a loop on hardware, where a sensor can return NaN, a clock can jump and a bad step must
//! never become a NaN or an unbounded torque (DESIGN §2; docs/deploy_faults.md).
//!
//! Each step checks, in this order:
//! 1. the time: the first step after [`GuardedController::new`] or [`GuardedController::reset`]
//!    sets t0 and needs only a finite `t`; every later one must advance by Ts from the last
//!    step, within `time_tolerance * Ts` ([`FaultStatus::BadTime`]);
//! 2. the measurement: every component finite and |x_i| <= `max_abs_state[i]`
//!    ([`FaultStatus::BadMeasurement`]);
//! 3. the step's signals: every field of the [`ControlOutput`] finite
//!    ([`FaultStatus::BadSignal`]).
//!
//! A bad step never reaches the block states: a bad time or measurement is refused before the
//! controller runs, and a bad signal rolls the controller back to its state before the step.
//! The fault latches: the step that finds it reports its cause, every later step reports
//! [`FaultStatus::Latched`] and returns the fault policy's torque without running the
//! controller, until [`GuardedController::reset`]; [`GuardedController::status`] keeps the
//! cause. Every torque returned, good or not, is finite and passes the optional output limit
//! `tau_max` and rate limit `tau_rate_max`.
//!
//! The simulation loop (`sim.rs`) calls [`Controller::step`] directly: none of this is on its path.

use super::{ControlOutput, Controller, ControllerConfig, Measurement};
use crate::error::{positive, ConfigError};

/// What a step found, as the C ABI passes it (`repr(u32)`).
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultStatus {
    /// A good step: the controller's torque (under the limits).
    Ok = 0,
    /// A component of the measurement is not finite or beyond `max_abs_state`.
    BadMeasurement = 1,
    /// `t` is not finite, or does not advance by Ts within `time_tolerance`.
    BadTime = 2,
    /// A signal of the step (a field of [`ControlOutput`]) is not finite.
    BadSignal = 3,
    /// A fault found by an earlier step holds until `reset`.
    Latched = 4,
}

/// The torque returned while a fault holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultPolicy {
    /// The last good torque, held.
    Hold,
    /// Zero torque (at once unless `tau_rate_max` is set: the rate limit holds on every torque).
    Zero,
    /// Towards zero at `tau_rate_max`, which this policy requires.
    Ramp,
}

/// The checks and limits of a [`GuardedController`] (scenario table `[safety]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardParams {
    /// The torque while a fault holds.
    pub policy: FaultPolicy,
    /// Largest |q|, |q'|, |th|, |th'| accepted [rad, rad/s, rad, rad/s]; > 0, infinity for none.
    pub max_abs_state: [f64; 4],
    /// Largest accepted |t - t_prev - Ts| as a fraction of Ts, in [0, 1).
    pub time_tolerance: f64,
    /// Output limit |tau_m| <= tau_max [N m] on every returned torque, if any.
    pub tau_max: Option<f64>,
    /// Rate limit |tau_m,k - tau_m,k-1| <= tau_rate_max Ts [N m/s] on every returned torque,
    /// if any; required by [`FaultPolicy::Ramp`].
    pub tau_rate_max: Option<f64>,
}

impl GuardParams {
    /// No output limits, the [`FaultPolicy::Zero`] policy, |x_i| <= 1e3 and a time tolerance of
    /// half a period: the defaults of the scenario table `[safety]`.
    pub const DEFAULT: GuardParams =
        GuardParams { policy: FaultPolicy::Zero, max_abs_state: [1e3; 4], time_tolerance: 0.5, tau_max: None, tau_rate_max: None };
}

impl Default for GuardParams {
    fn default() -> Self {
        GuardParams::DEFAULT
    }
}

/// One guarded step: the controller's signals and what the step found. `out` is always finite:
/// on a fault it repeats the signals of the last good step (zeros before the first), with
/// `out.tau_m` the torque returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardedOutput {
    pub out: ControlOutput,
    pub status: FaultStatus,
}

/// A [`Controller`] that turns bad input into a status and a safe torque (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardedController {
    inner: Controller,
    ts: f64,
    /// Largest accepted |t - t_prev - Ts| [s].
    time_slack: f64,
    params: GuardParams,
    /// Largest torque change per period [N m], from `tau_rate_max`.
    tau_step_max: Option<f64>,
    /// Time of the last good step; None until the first step after new/reset.
    t_prev: Option<f64>,
    /// The last good step's signals.
    last_good: ControlOutput,
    /// The torque returned by the last step (what the actuator holds) [N m].
    tau_applied: f64,
    /// The latched fault, [`FaultStatus::Ok`] if none.
    fault: FaultStatus,
}

const STATE_FIELDS: [&str; 4] = ["safety.max_q", "safety.max_dq", "safety.max_th", "safety.max_dth"];

impl GuardedController {
    /// The controller of `config` behind the checks of `guard`; every parameter is checked.
    pub fn new(config: &ControllerConfig, guard: &GuardParams) -> Result<Self, ConfigError> {
        let inner = Controller::new(config)?;
        for (field, &bound) in STATE_FIELDS.iter().zip(&guard.max_abs_state) {
            if !(bound > 0.0) {
                return Err(ConfigError { field, value: bound, allowed: "> 0 (infinity: no bound)" });
            }
        }
        let tol = guard.time_tolerance;
        if !(0.0..1.0).contains(&tol) {
            return Err(ConfigError { field: "safety.time_tolerance", value: tol, allowed: "finite, >= 0 and < 1" });
        }
        if let Some(tau_max) = guard.tau_max {
            positive("actuator.tau_max", tau_max)?;
        }
        let tau_step_max = match guard.tau_rate_max {
            Some(rate) => Some(positive("safety.tau_rate_max", rate)? * config.ts),
            None if guard.policy == FaultPolicy::Ramp => {
                return Err(ConfigError { field: "safety.tau_rate_max", value: f64::NAN, allowed: "finite and > 0 (policy ramp needs it)" })
            }
            None => None,
        };
        Ok(GuardedController {
            inner,
            ts: config.ts,
            time_slack: tol * config.ts,
            params: *guard,
            tau_step_max,
            t_prev: None,
            last_good: ControlOutput::default(),
            tau_applied: 0.0,
            fault: FaultStatus::Ok,
        })
    }

    /// Clears the fault and returns the controller to its initial state: the next step is t0.
    /// The torque the actuator holds is kept, so the rate limit goes on from it.
    pub fn reset(&mut self) {
        self.inner.reset();
        self.t_prev = None;
        self.last_good = ControlOutput::default();
        self.fault = FaultStatus::Ok;
    }

    /// [`FaultStatus::Ok`], or the cause of the latched fault (never `Latched`).
    pub fn status(&self) -> FaultStatus {
        self.fault
    }

    /// The controller inside, with the block states of the last good step.
    pub fn controller(&self) -> &Controller {
        &self.inner
    }

    /// The checks and limits.
    pub fn params(&self) -> &GuardParams {
        &self.params
    }

    /// One control period at time `t` for measurement `x`. Allocation-free; never panics; the
    /// torque `out.tau_m` is always finite and within the limits.
    pub fn step(&mut self, t: f64, x: &Measurement) -> GuardedOutput {
        if self.fault != FaultStatus::Ok {
            return self.faulted(FaultStatus::Latched);
        }
        if !self.time_ok(t) {
            return self.fault(FaultStatus::BadTime);
        }
        if !self.measurement_ok(x) {
            return self.fault(FaultStatus::BadMeasurement);
        }
        // Stepped in place, rolled back on a bad signal to a copy of the block states taken
        // before: the states only, not the whole controller (its designed filters and reference
        // are most of its size, and copying them doubled the step's time; docs/deploy_faults.md).
        let before = self.inner.states();
        let out = self.inner.step(t, x);
        if !finite_output(&out) {
            self.inner.restore(&before);
            return self.fault(FaultStatus::BadSignal);
        }
        self.t_prev = Some(t);
        self.last_good = out;
        let tau_m = self.limited(out.tau_m);
        self.last_good.tau_m = tau_m;
        GuardedOutput { out: self.last_good, status: FaultStatus::Ok }
    }

    /// What a step at `t` with measurement `x` would find in its input (checks 1 and 2 of the
    /// module docs), without stepping: [`FaultStatus::Ok`], `BadTime` or `BadMeasurement`.
    /// A robot's joints are checked all first, so that one joint's bad input stops every joint
    /// before any of them steps (`chain::controller`).
    pub fn check(&self, t: f64, x: &Measurement) -> FaultStatus {
        if self.fault != FaultStatus::Ok {
            FaultStatus::Latched
        } else if !self.time_ok(t) {
            FaultStatus::BadTime
        } else if !self.measurement_ok(x) {
            FaultStatus::BadMeasurement
        } else {
            FaultStatus::Ok
        }
    }

    /// Latches `cause` found elsewhere (another joint of the robot) and returns the policy's
    /// torque, as a step that found it would.
    pub fn latch(&mut self, cause: FaultStatus) -> GuardedOutput {
        self.fault(cause)
    }

    /// Latches `cause` found elsewhere after this period's good step: the torque of that step
    /// stands for this period, and the next step returns the policy's torque.
    pub fn latch_from_next(&mut self, cause: FaultStatus) {
        self.fault = cause;
    }

    #[inline(always)]
    fn time_ok(&self, t: f64) -> bool {
        match self.t_prev {
            None => t.is_finite(),
            // NaN compares false: a non-finite t fails here too.
            Some(t_prev) => (t - t_prev - self.ts).abs() <= self.time_slack,
        }
    }

    #[inline(always)]
    fn measurement_ok(&self, x: &Measurement) -> bool {
        // `<=` is false for NaN; an infinite component fails against a finite bound, and
        // against an infinite one is refused by is_finite.
        x.iter().zip(&self.params.max_abs_state).all(|(v, bound)| v.is_finite() && v.abs() <= *bound)
    }

    /// Latches `cause` and returns the policy's torque.
    #[cold]
    fn fault(&mut self, cause: FaultStatus) -> GuardedOutput {
        self.fault = cause;
        self.faulted(cause)
    }

    /// The policy's torque under the limits, with the last good signals.
    fn faulted(&mut self, status: FaultStatus) -> GuardedOutput {
        let target = match self.params.policy {
            FaultPolicy::Hold => self.last_good.tau_m,
            FaultPolicy::Zero | FaultPolicy::Ramp => 0.0,
        };
        let mut out = self.last_good;
        out.tau_m = self.limited(target);
        GuardedOutput { out, status }
    }

    /// `tau` under the output and rate limits; becomes the applied torque. Finite when `tau`
    /// and the applied torque are (both always are).
    #[inline(always)]
    fn limited(&mut self, tau: f64) -> f64 {
        let mut tau = tau;
        if let Some(step) = self.tau_step_max {
            tau = tau.clamp(self.tau_applied - step, self.tau_applied + step);
        }
        if let Some(tau_max) = self.params.tau_max {
            tau = tau.clamp(-tau_max, tau_max);
        }
        self.tau_applied = tau;
        tau
    }
}

#[inline(always)]
fn finite_output(o: &ControlOutput) -> bool {
    // A sum of finite numbers can overflow to infinity, so each is tested.
    [o.q_d, o.th_d, o.tau, o.u0, o.u_d, o.tau_m, o.sigma, o.dhat].iter().all(|v| v.is_finite())
}
