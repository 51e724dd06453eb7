//! Time functions for the reference q_d(t) and the disturbances tau_f(t), tau_ext(t):
//! sums of constant, step, sine and quintic terms, held in a fixed-size array (no allocation).

use crate::error::{finite, ConfigError};
use crate::lane::{cos, sin, Lane};

/// Most terms one signal may sum.
pub const MAX_TERMS: usize = 8;

/// The shape of one term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TermKind {
    /// `amplitude` for all t.
    Constant,
    /// `amplitude` for t >= t0, 0 before.
    Step,
    /// `amplitude sin(omega (t - t0) + phase)` for t >= t0, 0 before.
    Sine,
    /// From 0 to `amplitude` over [t0, t0 + duration] along the minimum-jerk quintic
    /// `amplitude (10 r^3 - 15 r^4 + 6 r^5)`, r = (t - t0)/duration (T-eq. 48): value, velocity
    /// and acceleration are continuous, velocity and acceleration zero at both ends.
    Quintic,
}

/// One term of a signal (`L` = f64 for one run, a [`Lane`] of runs side by side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term<L = f64> {
    pub kind: TermKind,
    /// Amplitude, in the unit of the signal (rad for q_d, N m for torques).
    pub amplitude: L,
    /// Angular frequency [rad/s] (sine only).
    pub omega: L,
    /// Phase [rad] (sine only).
    pub phase: L,
    /// Start time [s] (step, sine and quintic).
    pub t0: L,
    /// Duration of the move [s] (quintic only; > 0).
    pub duration: L,
}

impl Term {
    /// A term that is zero everywhere.
    pub const ZERO: Term = Term { kind: TermKind::Constant, amplitude: 0.0, omega: 0.0, phase: 0.0, t0: 0.0, duration: 0.0 };

    /// A term of `kind` and `amplitude` from t = 0, with no frequency, phase or duration.
    pub const fn level(kind: TermKind, amplitude: f64) -> Term {
        Term { kind, amplitude, omega: 0.0, phase: 0.0, t0: 0.0, duration: 0.0 }
    }

    /// `amplitude sin(omega t)`.
    pub const fn sine(amplitude: f64, omega: f64) -> Term {
        Term { kind: TermKind::Sine, amplitude, omega, phase: 0.0, t0: 0.0, duration: 0.0 }
    }

}

impl<L: Lane> Term<L> {
    /// The terms of `lane(0)`, `lane(1)`, ... side by side (all of the same kind).
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a Term) -> Self {
        Term {
            kind: lane(0).kind,
            amplitude: L::from_fn(|i| lane(i).amplitude),
            omega: L::from_fn(|i| lane(i).omega),
            phase: L::from_fn(|i| lane(i).phase),
            t0: L::from_fn(|i| lane(i).t0),
            duration: L::from_fn(|i| lane(i).duration),
        }
    }

    /// The quintic move's progress r = (t - t0)/duration, clamped to [0, 1].
    #[inline(always)]
    fn progress(&self, t: L) -> L {
        ((t - self.t0) / self.duration).clamp(L::splat(0.0), L::splat(1.0))
    }

    /// `f(started)` where some lane has started (t >= t0), 0 in the lanes that have not; no
    /// evaluation at all before every lane's t0.
    #[inline(always)]
    fn from_t0(&self, t: L, f: impl FnOnce() -> L) -> L {
        let started = t.ge(self.t0);
        let zero = L::splat(0.0);
        if L::any(started) {
            L::select(started, f(), zero)
        } else {
            zero
        }
    }

    /// The sine's argument omega (t - t0) + phase.
    #[inline(always)]
    fn argument(&self, t: L) -> L {
        self.omega * (t - self.t0) + self.phase
    }

    #[inline(always)]
    pub(crate) fn value(&self, t: L) -> L {
        match self.kind {
            TermKind::Constant => self.amplitude,
            TermKind::Step => L::select(t.ge(self.t0), self.amplitude, L::splat(0.0)),
            TermKind::Sine => self.from_t0(t, || self.amplitude * sin(self.argument(t))),
            TermKind::Quintic => {
                // T-eq. 48 in Horner form: r^3 (10 + r (-15 + 6 r)).
                let r = self.progress(t);
                self.amplitude * r * r * r * (L::splat(10.0) + r * (L::splat(-15.0) + L::splat(6.0) * r))
            }
        }
    }

    /// Time derivative, with the step's impulse left out (a reference step has q_d' = 0).
    #[inline(always)]
    fn derivative(&self, t: L) -> L {
        match self.kind {
            TermKind::Sine => self.from_t0(t, || self.amplitude * self.omega * cos(self.argument(t))),
            TermKind::Quintic => {
                // d/dt of T-eq. 48: (amplitude/duration) 30 r^2 (1 - r)^2, zero outside the move.
                let r = self.progress(t);
                let rest = L::splat(1.0) - r;
                self.amplitude / self.duration * L::splat(30.0) * r * r * rest * rest
            }
            TermKind::Constant | TermKind::Step => L::splat(0.0),
        }
    }
}

/// A sum of up to [`MAX_TERMS`] terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signal<L = f64> {
    terms: [Term<L>; MAX_TERMS],
    len: usize,
}

impl Default for Signal {
    fn default() -> Self {
        Signal::zero()
    }
}

impl Signal {
    /// The signal that is zero for all t.
    pub const fn zero() -> Self {
        Signal { terms: [Term::ZERO; MAX_TERMS], len: 0 }
    }

    /// A signal from its terms; `field` names it in errors (e.g. `disturbance.tau_f`).
    pub fn new(field: &'static str, terms: &[Term]) -> Result<Self, ConfigError> {
        if terms.len() > MAX_TERMS {
            return Err(ConfigError { field, value: terms.len() as f64, allowed: "at most 8 terms" });
        }
        let mut signal = Signal::zero();
        for term in terms {
            finite(field, term.amplitude)?;
            finite(field, term.omega)?;
            finite(field, term.phase)?;
            finite(field, term.t0)?;
            if term.kind == TermKind::Quintic && !(term.duration > 0.0 && term.duration.is_finite()) {
                return Err(ConfigError { field, value: term.duration, allowed: "a quintic's duration: finite numbers > 0" });
            }
            signal.terms[signal.len] = *term;
            signal.len += 1;
        }
        Ok(signal)
    }

    /// The terms of this signal.
    pub fn terms(&self) -> &[Term] {
        &self.terms[..self.len]
    }

    /// Value at time `t` (see [`Signal::value_lanes`]).
    #[inline(always)]
    pub fn value(&self, t: f64) -> f64 {
        self.value_lanes(t)
    }

    /// Time derivative at `t` (see [`Signal::derivative_lanes`]).
    #[inline(always)]
    pub fn derivative(&self, t: f64) -> f64 {
        self.derivative_lanes(t)
    }
}

impl<L: Lane> Signal<L> {
    /// The signals `lane(0)`, `lane(1)`, ... side by side (terms of the same kinds in order).
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a Signal + Copy) -> Self {
        let mut terms = [Term::stack(|_| &Term::ZERO); MAX_TERMS];
        let len = lane(0).len;
        for (j, term) in terms[..len].iter_mut().enumerate() {
            *term = Term::stack(|i| &lane(i).terms[j]);
        }
        Signal { terms, len }
    }

    /// The kinds of the terms, in order: signals of one shape stack.
    pub fn shape(&self) -> impl Iterator<Item = TermKind> + '_ {
        self.terms[..self.len].iter().map(|t| t.kind)
    }

    /// Value at time `t`: the terms summed in order, from -0.0 (the neutral element of
    /// addition, so a single term's value comes out bit for bit).
    #[inline(always)]
    pub fn value_lanes(&self, t: f64) -> L {
        let t = L::splat(t);
        if self.len == 1 {
            // The usual single term without the loop: -0.0 + v is v.
            return self.terms[0].value(t);
        }
        // A loop, not `Iterator::fold`: the same sum in fewer instructions (docs/performance.md,
        // "The loop around the ABAs").
        let mut sum = L::splat(-0.0);
        for term in &self.terms[..self.len] {
            sum += term.value(t);
        }
        sum
    }

    /// Time derivative at `t` (steps contribute 0), summed as [`Signal::value_lanes`].
    #[inline(always)]
    pub fn derivative_lanes(&self, t: f64) -> L {
        let t = L::splat(t);
        if self.len == 1 {
            return self.terms[0].derivative(t);
        }
        let mut sum = L::splat(-0.0);
        for term in &self.terms[..self.len] {
            sum += term.derivative(t);
        }
        sum
    }
}
