//! Backstepping disturbance observer on the link side (eqs. 6-10, errata E1, E2).
//!
//! Nominal link G_n(s) = (D s + K)/(M s^2 + D s + K) from th to q (eq. 6). The observer
//! estimates the disturbance at the motor-angle input,
//! dhat = Q(s) G_n^-1(s) [q] - Q(s) [v]  (T-eq. 9),
//! with Q(s) = w^m/(s + w)^m (eq. 9 with E1) and v either the command u_b (standard DOB) or the
//! measured th. The motor reference is th_d = u_b = th_c - dhat (eq. 10).

use crate::error::{positive, ConfigError};
use crate::filter::{Continuous, Discrete, FilterState, MAX_ORDER};
use crate::lane::Lane;
use crate::plant::PlantParams;

/// What the observer takes as the link-side input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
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

/// The DOB block: its two discretised filters (its state is a [`DobState`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dob<L = f64> {
    q: Discrete<L>,
    q_gn_inv: Discrete<L>,
    input: DobInput,
}

/// What a DOB step changes: the filter states and whether they have started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DobState<L = f64> {
    q_state: FilterState<L>,
    q_gn_inv_state: FilterState<L>,
    started: bool,
}

impl<L: Lane> Default for DobState<L> {
    fn default() -> Self {
        DobState { q_state: FilterState::default(), q_gn_inv_state: FilterState::default(), started: false }
    }
}

impl<L: Lane> DobState<L> {
    /// Forgets the filter history; the next step starts both filters at rest at the measured q.
    pub fn reset(&mut self) {
        self.started = false;
    }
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
        Ok(Dob { q: Discrete::zoh(&q, ts), q_gn_inv: Discrete::zoh(&q_gn_inv, ts), input: params.input })
    }

    /// Q(s) G_n^-1(s) = [w/(s+w)]^(m-1) * w (M s^2 + D s + K) / ((s + w)(D s + K)) (T-eq. 9b):
    /// m - 1 lags, then one biproper second-order section, so no improper factor ever appears.
    fn q_gn_inv(order: usize, w: f64, model: &PlantParams) -> Result<Continuous, ConfigError> {
        let (m, d, k) = (model.m, model.d, model.k);
        let section = Continuous::biquad(w * m / d, w, w * k / d, k / d + w, w * k / d);
        Continuous::lag_chain(order - 1, w).then(&section)
    }
}

impl<L: Lane> Dob<L> {
    /// The observers of `lane(0)`, `lane(1)`, ... (one order and input) side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a Dob + Copy) -> Self {
        Dob { q: Discrete::stack(move |i| &lane(i).q), q_gn_inv: Discrete::stack(move |i| &lane(i).q_gn_inv), input: lane(0).input }
    }

    /// The discretised Q(s) and Q(s) G_n^-1(s), for inspection and tests.
    pub fn filters(&self) -> (&Discrete<L>, &Discrete<L>) {
        (&self.q, &self.q_gn_inv)
    }

    /// The order m of Q and the input, for grouping runs that step side by side.
    pub fn shape(&self) -> (usize, DobInput) {
        (self.q.n, self.input)
    }

    /// One period: returns (th_d, dhat) for the link command `th_c` and measured `q`, `th`.
    #[inline(always)]
    pub fn step(&self, state: &mut DobState<L>, th_c: L, q: L, th: L) -> (L, L) {
        self.start_at(state, q);
        // One dispatch on the order m per period; Q G_n^-1 has order m + 1.
        match self.q.n {
            1 => self.step_n::<1, 2>(state, th_c, q, th),
            2 => self.step_n::<2, 3>(state, th_c, q, th),
            3 => self.step_n::<3, 4>(state, th_c, q, th),
            4 => self.step_n::<4, 5>(state, th_c, q, th),
            5 => self.step_n::<5, 6>(state, th_c, q, th),
            _ => self.step_n::<6, 7>(state, th_c, q, th),
        }
    }

    /// [`Dob::step`] for Q of order `M` and Q G_n^-1 of order `G` = M + 1.
    #[inline(always)]
    fn step_n<const M: usize, const G: usize>(&self, state: &mut DobState<L>, th_c: L, q: L, th: L) -> (L, L) {
        // Q is strictly proper (D = 0): its output does not depend on this period's u_b.
        let dhat = self.q_gn_inv.output_n::<G>(&state.q_gn_inv_state, q) - self.q.output_n::<M>(&state.q_state, L::splat(0.0));
        let u_b = th_c - dhat;
        let v = match self.input {
            DobInput::Command => u_b,
            DobInput::Measured => th,
        };
        self.q_gn_inv.advance_n::<G>(&mut state.q_gn_inv_state, q);
        self.q.advance_n::<M>(&mut state.q_state, v);
        (u_b, dhat)
    }

    /// Corrects the period just stepped under an actuator limit (T-eq. 49), in the lanes
    /// `clipped`: fed the command, the observer is given the motor reference `th_d_applied`
    /// that the applied torque realised instead of the `th_d` it computed, so that it does not
    /// integrate what the actuator could not do; fed the measured th, it already saw what
    /// happened and nothing changes. Inlined, as the limit's stage that calls it is in the
    /// batch's kernels (`Lane::NEEDS_INLINING`).
    #[inline(always)]
    pub fn condition(&self, state: &mut DobState<L>, clipped: L::Mask, th_d: L, th_d_applied: L) {
        if self.input == DobInput::Command {
            let mut corrected = state.q_state;
            self.q.correct_input(&mut corrected, th_d_applied - th_d);
            for (x, c) in state.q_state.x.iter_mut().zip(corrected.x) {
                *x = L::select(clipped, c, *x);
            }
        }
    }

    #[inline(always)]
    fn start_at(&self, state: &mut DobState<L>, q: L) {
        if !state.started {
            // At rest at q both filters read q (both DC gains are 1), so dhat starts at 0.
            state.q_state = self.q.rest(q);
            state.q_gn_inv_state = self.q_gn_inv.rest(q);
            state.started = true;
        }
    }
}
