//! Time functions for the reference q_d(t) and the disturbances tau_f(t), tau_ext(t):
//! sums of constant, step, sine and quintic terms, held in a fixed-size array (no allocation).

use crate::error::{finite, ConfigError};
use crate::math::{cos, sin};

/// Most terms one signal may sum.
pub const MAX_TERMS: usize = 8;

/// The shape of one term.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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

/// One term of a signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    pub kind: TermKind,
    /// Amplitude, in the unit of the signal (rad for q_d, N m for torques).
    pub amplitude: f64,
    /// Angular frequency [rad/s] (sine only).
    pub omega: f64,
    /// Phase [rad] (sine only).
    pub phase: f64,
    /// Start time [s] (step, sine and quintic).
    pub t0: f64,
    /// Duration of the move [s] (quintic only; > 0).
    pub duration: f64,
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

    /// The quintic move's progress r = (t - t0)/duration, clamped to [0, 1].
    #[inline(always)]
    fn progress(&self, t: f64) -> f64 {
        ((t - self.t0) / self.duration).clamp(0.0, 1.0)
    }

    #[inline(always)]
    pub(crate) fn value(&self, t: f64) -> f64 {
        match self.kind {
            TermKind::Constant => self.amplitude,
            TermKind::Step if t >= self.t0 => self.amplitude,
            TermKind::Sine if t >= self.t0 => self.amplitude * sin(self.omega * (t - self.t0) + self.phase),
            TermKind::Quintic => {
                // T-eq. 48 in Horner form: r^3 (10 + r (-15 + 6 r)).
                let r = self.progress(t);
                self.amplitude * r * r * r * (10.0 + r * (-15.0 + 6.0 * r))
            }
            _ => 0.0,
        }
    }

    /// Time derivative, with the step's impulse left out (a reference step has q_d' = 0).
    #[inline(always)]
    fn derivative(&self, t: f64) -> f64 {
        match self.kind {
            TermKind::Sine if t >= self.t0 => {
                self.amplitude * self.omega * cos(self.omega * (t - self.t0) + self.phase)
            }
            TermKind::Quintic => {
                // d/dt of T-eq. 48: (amplitude/duration) 30 r^2 (1 - r)^2, zero outside the move.
                let r = self.progress(t);
                let rest = 1.0 - r;
                self.amplitude / self.duration * 30.0 * r * r * rest * rest
            }
            _ => 0.0,
        }
    }
}

/// A sum of up to [`MAX_TERMS`] terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signal {
    terms: [Term; MAX_TERMS],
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

    /// Value at time `t`: the terms summed in order, from -0.0 (the neutral element of
    /// addition, so a single term's value comes out bit for bit).
    #[inline(always)]
    pub fn value(&self, t: f64) -> f64 {
        if self.len == 1 {
            // The usual single term without the loop: -0.0 + v is v.
            return self.terms[0].value(t);
        }
        self.terms().iter().fold(-0.0, |sum, term| sum + term.value(t))
    }

    /// Time derivative at `t` (steps contribute 0), summed as [`Signal::value`].
    #[inline(always)]
    pub fn derivative(&self, t: f64) -> f64 {
        if self.len == 1 {
            return self.terms[0].derivative(t);
        }
        self.terms().iter().fold(-0.0, |sum, term| sum + term.derivative(t))
    }
}
