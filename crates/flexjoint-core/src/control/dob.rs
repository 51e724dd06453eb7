//! Backstepping disturbance observer on the link side (eqs. 6-10, errata E1, E2).
//!
//! Nominal link G_n(s) = (D s + K)/(M s^2 + D s + K) from th to q (eq. 6). The observer
//! estimates the disturbance at the motor-angle input,
//! dhat = Q(s) G_n^-1(s) [q] - Q(s) [v]  (T-eq. 9),
//! with Q(s) = w^m/(s + w)^m (eq. 9 with E1) and v either the command u_b (standard DOB) or the
//! measured th. The motor reference is th_d = u_b = th_c - dhat (eq. 10).

use crate::error::{positive, ConfigError};
use crate::filter::{Continuous, Discrete, FilterState, MAX_ORDER};
use crate::plant::PlantParams;

/// What the observer takes as the link-side input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DobInput {
    /// The command u_b = th_d (standard DOB): the motor loop's tracking error is compensated too.
    Command,
    /// The measured motor angle th: only the link-side disturbance is estimated.
    Measured,
}

/// Design parameters of the DOB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DobParams {
    /// Order m of Q(s), 1 ..= 6 (G_n has relative degree 1, so m >= 1 keeps Q G_n^-1 proper).
    pub order: usize,
    /// Cut-off frequency w of Q(s) [rad/s].
    pub cutoff: f64,
    pub input: DobInput,
}

/// The DOB block: its two discretised filters and their states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dob {
    q: Discrete,
    q_gn_inv: Discrete,
    input: DobInput,
    q_state: FilterState,
    q_gn_inv_state: FilterState,
    started: bool,
}

/// The part of a [`Dob`] its step changes (the designed filters left out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DobState {
    q_state: FilterState,
    q_gn_inv_state: FilterState,
    started: bool,
}

impl Dob {
    /// Designs both filters for the nominal `model`, discretised by ZOH at `ts`.
    pub fn new(params: &DobParams, model: &PlantParams, ts: f64) -> Result<Self, ConfigError> {
        if params.order < 1 || params.order > MAX_ORDER - 1 {
            return Err(ConfigError { field: "controller.dob.order", value: params.order as f64, allowed: "integers 1 ..= 6" });
        }
        let w = positive("controller.dob.cutoff", params.cutoff)?;
        if !(model.d > 0.0) {
            return Err(ConfigError { field: "model.D", value: model.d, allowed: "> 0 when the DOB is on (G_n^-1 is improper for D = 0)" });
        }
        let q = Continuous::lag_chain(params.order, w);
        let q_gn_inv = Self::q_gn_inv(params.order, w, model)?;
        Ok(Dob {
            q: Discrete::zoh(&q, ts),
            q_gn_inv: Discrete::zoh(&q_gn_inv, ts),
            input: params.input,
            q_state: FilterState::default(),
            q_gn_inv_state: FilterState::default(),
            started: false,
        })
    }

    /// Q(s) G_n^-1(s) = [w/(s+w)]^(m-1) * w (M s^2 + D s + K) / ((s + w)(D s + K)) (T-eq. 9b):
    /// m - 1 lags, then one biproper second-order section, so no improper factor ever appears.
    fn q_gn_inv(order: usize, w: f64, model: &PlantParams) -> Result<Continuous, ConfigError> {
        let (m, d, k) = (model.m, model.d, model.k);
        let section = Continuous::biquad(w * m / d, w, w * k / d, k / d + w, w * k / d);
        Continuous::lag_chain(order - 1, w).then(&section)
    }

    /// The discretised Q(s) and Q(s) G_n^-1(s), for inspection and tests.
    pub fn filters(&self) -> (&Discrete, &Discrete) {
        (&self.q, &self.q_gn_inv)
    }

    /// Forgets the filter history; the next step starts both filters at rest at the measured q.
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// What a step changes: the filter states and whether they have started.
    #[inline(always)]
    pub(crate) fn state(&self) -> DobState {
        DobState { q_state: self.q_state, q_gn_inv_state: self.q_gn_inv_state, started: self.started }
    }

    /// Back to a [`Dob::state`] taken earlier.
    pub(crate) fn restore(&mut self, state: &DobState) {
        self.q_state = state.q_state;
        self.q_gn_inv_state = state.q_gn_inv_state;
        self.started = state.started;
    }

    /// One period: returns (th_d, dhat) for the link command `th_c` and measured `q`, `th`.
    #[inline(always)]
    pub fn step(&mut self, th_c: f64, q: f64, th: f64) -> (f64, f64) {
        self.start_at(q);
        // One dispatch on the order m per period; Q G_n^-1 has order m + 1.
        match self.q.n {
            1 => self.step_n::<1, 2>(th_c, q, th),
            2 => self.step_n::<2, 3>(th_c, q, th),
            3 => self.step_n::<3, 4>(th_c, q, th),
            4 => self.step_n::<4, 5>(th_c, q, th),
            5 => self.step_n::<5, 6>(th_c, q, th),
            _ => self.step_n::<6, 7>(th_c, q, th),
        }
    }

    /// [`Dob::step`] for Q of order `M` and Q G_n^-1 of order `G` = M + 1.
    #[inline(always)]
    fn step_n<const M: usize, const G: usize>(&mut self, th_c: f64, q: f64, th: f64) -> (f64, f64) {
        let (u_b, dhat) = self.estimate_n::<M, G>(th_c, q);
        let v = match self.input {
            DobInput::Command => u_b,
            DobInput::Measured => th,
        };
        self.advance_n::<M, G>(q, v);
        (u_b, dhat)
    }

    #[inline(always)]
    fn estimate_n<const M: usize, const G: usize>(&self, th_c: f64, q: f64) -> (f64, f64) {
        // Q is strictly proper (D = 0): its output does not depend on this period's u_b.
        let dhat = self.q_gn_inv.output_n::<G>(&self.q_gn_inv_state, q) - self.q.output_n::<M>(&self.q_state, 0.0);
        (th_c - dhat, dhat)
    }

    #[inline(always)]
    fn advance_n<const M: usize, const G: usize>(&mut self, q: f64, v: f64) {
        self.q_gn_inv.advance_n::<G>(&mut self.q_gn_inv_state, q);
        self.q.advance_n::<M>(&mut self.q_state, v);
    }

    /// One period under an actuator limit, in two halves: the estimate (th_d, dhat) now, and
    /// [`Dob::advance_conditioned`] once the applied torque is known (T-eq. 49).
    pub fn estimate(&mut self, th_c: f64, q: f64) -> (f64, f64) {
        self.start_at(q);
        // The plain loops over the order (equal to the unrolled ones bit for bit, tests/filters.rs).
        let dhat = self.q_gn_inv.output(&self.q_gn_inv_state, q) - self.q.output(&self.q_state, 0.0);
        (th_c - dhat, dhat)
    }

    /// Advances both filters after [`Dob::estimate`]: fed the command, the observer is given the
    /// reference `th_d_applied` that the applied torque realises (conditioning, T-eq. 49), so it
    /// does not integrate what the actuator could not do; fed the measurement, it reads `th`.
    pub fn advance_conditioned(&mut self, q: f64, th: f64, th_d_applied: f64) {
        let v = match self.input {
            DobInput::Command => th_d_applied,
            DobInput::Measured => th,
        };
        self.q_gn_inv.advance(&mut self.q_gn_inv_state, q);
        self.q.advance(&mut self.q_state, v);
    }

    fn start_at(&mut self, q: f64) {
        if !self.started {
            // At rest at q both filters read q (both DC gains are 1), so dhat starts at 0.
            self.q_state = self.q.rest(q);
            self.q_gn_inv_state = self.q_gn_inv.rest(q);
            self.started = true;
        }
    }
}
