//! The disturbance torques of eq. 1, and their evaluation in the loop with every distinct sine
//! computed once per time.
//!
//! The loop needs both disturbances at every RK4 stage time, and the sine is most of their
//! cost. Terms of either signal that share a sine argument omega (t - t0) + phase (the paper's
//! tau_f = 100 sin 5t and tau_ext = 10 sin 5t do) share one evaluation of it, which each
//! signal then scales by its own amplitude. Across the lanes of a batch the same holds: where
//! every lane has the same argument (a batch that varies amplitudes, gains or the plant, not the
//! frequency), the sine is computed once, as one number, for all of them.

use crate::lane::{sin, Lane};
use crate::signal::{Signal, Term, TermKind, MAX_TERMS};

/// The disturbance torques of eq. 1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Disturbances {
    /// Matched (motor-side) disturbance tau_f(t) [N m].
    pub tau_f: Signal,
    /// Mismatched (link-side) disturbance tau_ext(t) [N m].
    pub tau_ext: Signal,
}

impl Disturbances {
    /// Both disturbances of the paper's Section IV, as `scenarios/paper/proposed_both.toml`
    /// sets them: tau_f = 100 sin 5t, tau_ext = 10 sin 5t [N m].
    pub fn paper_both() -> Disturbances {
        let sine = |field, amplitude| {
            Signal::new(field, &[Term::sine(amplitude, 5.0)]).expect("one sine term")
        };
        Disturbances { tau_f: sine("disturbance.tau_f", 100.0), tau_ext: sine("disturbance.tau_ext", 10.0) }
    }
}

/// Most distinct sine arguments: every term of both signals.
pub const MAX_SINES: usize = 2 * MAX_TERMS;

/// One distinct sine argument omega (t - t0) + phase, and the amplitude it has in tau_f
/// (index 0) and tau_ext (index 1): the sum of the amplitudes of that signal's terms with this
/// argument. A signal without such a term has `present` false and gets nothing added, not even
/// a zero (which would turn the empty sum -0.0 into +0.0).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Carrier<L> {
    omega: L,
    t0: L,
    phase: L,
    amplitude: [L; 2],
    present: [bool; 2],
    /// (omega, t0, phase) when every lane has these bits (always, for one lane): the sine is
    /// then one scalar sine, spread over the lanes. The same bits as the lane sine, which is the
    /// scalar sine lane by lane (lane/sine.rs), at a fraction of its cost.
    common: Option<[f64; 3]>,
}

/// Which evaluation a [`SharedSines`] needs, decided once: the common cases carry no loops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Form {
    /// No terms at all: both torques are -0.0 (the empty sum).
    Quiet,
    /// Both torques multiples of one sine and nothing else (the paper's tau_f and tau_ext): one
    /// carrier present in both signals, no constants or steps.
    OneSine,
    General,
}

/// [`Disturbances`] prepared for evaluation at many times (T-eq. 19): each signal is its
/// constant and step terms, summed in order from -0.0, then, for each distinct sine argument in
/// order of first appearance, that sine times the signal's summed amplitude on it. For signals
/// whose sine terms all differ in argument this is [`Signal::value`] up to the order of the
/// sum; for the usual one sine term per signal it is bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SharedSines<L = f64> {
    carriers: [Carrier<L>; MAX_SINES],
    n_carriers: usize,
    /// Terms without a sine (constant, step, quintic) of tau_f (index 0) and tau_ext (index 1).
    levels: [[Term<L>; MAX_TERMS]; 2],
    n_levels: [usize; 2],
    form: Form,
}

/// What the evaluations of two [`SharedSines`] have in common when they can run side by side:
/// the form, which carrier is present in which signal, and the kinds of the other terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SinesShape {
    form: Form,
    n_carriers: usize,
    present: [[bool; 2]; MAX_SINES],
    levels: [[Option<TermKind>; MAX_TERMS]; 2],
}

impl SharedSines {
    pub fn new(d: &Disturbances) -> Self {
        let mut out = SharedSines {
            carriers: [Carrier { omega: 0.0, t0: 0.0, phase: 0.0, amplitude: [0.0; 2], present: [false; 2], common: None }; MAX_SINES],
            n_carriers: 0,
            levels: [[Term::ZERO; MAX_TERMS]; 2],
            n_levels: [0; 2],
            form: Form::General,
        };
        for (i, signal) in [&d.tau_f, &d.tau_ext].into_iter().enumerate() {
            for term in signal.terms() {
                match term.kind {
                    TermKind::Sine => {
                        let c = out.carrier_index(term.omega, term.t0, term.phase);
                        out.carriers[c].amplitude[i] += term.amplitude;
                        out.carriers[c].present[i] = true;
                    }
                    TermKind::Constant | TermKind::Step | TermKind::Quintic => {
                        out.levels[i][out.n_levels[i]] = *term;
                        out.n_levels[i] += 1;
                    }
                }
            }
        }
        out.form = match (out.n_carriers, out.n_levels) {
            (0, [0, 0]) => Form::Quiet,
            (1, [0, 0]) if out.carriers[0].present == [true; 2] => Form::OneSine,
            _ => Form::General,
        };
        out
    }

    /// Index of the carrier with this argument, added if new. Equal means equal bits: the same
    /// sine, bit for bit.
    fn carrier_index(&mut self, omega: f64, t0: f64, phase: f64) -> usize {
        let key = argument_bits(omega, t0, phase);
        let known = self.carriers[..self.n_carriers].iter().position(|c| argument_bits(c.omega, c.t0, c.phase) == key);
        known.unwrap_or_else(|| {
            let common = Some([omega, t0, phase]);
            self.carriers[self.n_carriers] = Carrier { omega, t0, phase, amplitude: [0.0; 2], present: [false; 2], common };
            self.n_carriers += 1;
            self.n_carriers - 1
        })
    }

    /// What must agree for another run's disturbances to be evaluated side by side with these.
    pub fn shape(&self) -> SinesShape {
        let mut shape = SinesShape { form: self.form, n_carriers: self.n_carriers, present: [[false; 2]; MAX_SINES], levels: [[None; MAX_TERMS]; 2] };
        for (present, c) in shape.present.iter_mut().zip(&self.carriers[..self.n_carriers]) {
            *present = c.present;
        }
        for i in 0..2 {
            for (kind, term) in shape.levels[i].iter_mut().zip(&self.levels[i][..self.n_levels[i]]) {
                *kind = Some(term.kind);
            }
        }
        shape
    }
}

impl<L: Lane> SharedSines<L> {
    /// The disturbances of `lane(0)`, `lane(1)`, ... side by side (all of one [`SinesShape`]).
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a SharedSines + Copy) -> Self {
        let first = lane(0);
        let zero = Carrier { omega: L::splat(0.0), t0: L::splat(0.0), phase: L::splat(0.0), amplitude: [L::splat(0.0); 2], present: [false; 2], common: None };
        let mut carriers = [zero; MAX_SINES];
        for (j, c) in carriers[..first.n_carriers].iter_mut().enumerate() {
            let of = move |i: usize| &lane(i).carriers[j];
            let first_argument = argument_bits(of(0).omega, of(0).t0, of(0).phase);
            let shared = (1..L::WIDTH).all(|i| argument_bits(of(i).omega, of(i).t0, of(i).phase) == first_argument);
            *c = Carrier {
                omega: L::from_fn(|i| of(i).omega),
                t0: L::from_fn(|i| of(i).t0),
                phase: L::from_fn(|i| of(i).phase),
                amplitude: [L::from_fn(|i| of(i).amplitude[0]), L::from_fn(|i| of(i).amplitude[1])],
                present: first.carriers[j].present,
                common: if shared { first.carriers[j].common } else { None },
            };
        }
        let mut levels = [[Term::stack(|_| &Term::ZERO); MAX_TERMS]; 2];
        for (s, signal) in levels.iter_mut().enumerate() {
            for (j, term) in signal[..first.n_levels[s]].iter_mut().enumerate() {
                *term = Term::stack(|i| &lane(i).levels[s][j]);
            }
        }
        SharedSines { carriers, n_carriers: first.n_carriers, levels, n_levels: first.n_levels, form: first.form }
    }

    /// Number of distinct sines evaluated per time.
    pub fn n_sines(&self) -> usize {
        self.n_carriers
    }

    /// (tau_f(t), tau_ext(t)).
    #[inline(always)]
    pub fn at(&self, t: f64) -> [L; 2] {
        match self.form {
            Form::Quiet => [L::splat(-0.0); 2],
            Form::OneSine => one_sine(&self.carriers[0], t),
            Form::General => {
                if L::NEEDS_INLINING {
                    self.general(t)
                } else {
                    self.general_out_of_line(t)
                }
            }
        }
    }

    /// [`Self::general`] as a call of its own, so that its loops stay out of the simulation
    /// loop, which is compiled once for all forms and would otherwise pay for them in the
    /// simpler forms (docs/performance.md, "Measured design decisions"); not for
    /// [`Lane::NEEDS_INLINING`] lanes.
    #[inline(never)]
    fn general_out_of_line(&self, t: f64) -> [L; 2] {
        self.general(t)
    }

    /// T-eq. 19 with loops over the levels and carriers.
    #[inline(always)]
    fn general(&self, t: f64) -> [L; 2] {
        let mut out = self.levels_at(L::splat(t));
        for c in &self.carriers[..self.n_carriers] {
            let started = L::splat(t).ge(c.t0);
            let s = if L::any(started) { L::select(started, c.sine(t), L::splat(0.0)) } else { L::splat(0.0) };
            c.add_to(&mut out, s, started);
        }
        out
    }

    /// The terms without a sine (constant, step, quintic) of both signals at `t`, each sum
    /// from -0.0.
    #[inline(always)]
    fn levels_at(&self, t: L) -> [L; 2] {
        let mut out = [L::splat(-0.0); 2];
        for (sum, (levels, &n)) in out.iter_mut().zip(self.levels.iter().zip(&self.n_levels)) {
            for level in &levels[..n] {
                *sum += level.value(t);
            }
        }
        out
    }
}

/// T-eq. 19 for one carrier present in both signals and no levels: -0.0 + y is y, and before
/// t0 each term adds 0.0.
#[inline(always)]
fn one_sine<L: Lane>(c: &Carrier<L>, t: f64) -> [L; 2] {
    let started = L::splat(t).ge(c.t0);
    let zero = L::splat(0.0);
    if L::any(started) {
        let s = c.sine(t);
        [L::select(started, c.amplitude[0] * s, zero), L::select(started, c.amplitude[1] * s, zero)]
    } else {
        [zero; 2]
    }
}

/// A sine argument omega (t - t0) + phase as bits: equal bits, the same sine bit for bit.
fn argument_bits(omega: f64, t0: f64, phase: f64) -> [u64; 3] {
    [omega.to_bits(), t0.to_bits(), phase.to_bits()]
}

impl<L: Lane> Carrier<L> {
    /// sin(omega (t - t0) + phase) at the loop's time `t`, the same in every lane.
    #[inline(always)]
    fn sine(&self, t: f64) -> L {
        match self.common {
            Some([omega, t0, phase]) => L::splat(sin(omega * (t - t0) + phase)),
            None => sin(self.omega * (L::splat(t) - self.t0) + self.phase),
        }
    }

    /// Adds this carrier's terms, with `s` its sine: amplitude times s from t0 on (`started`),
    /// 0.0 before (as `Term::value`), to the signals that have such terms.
    #[inline(always)]
    fn add_to(&self, out: &mut [L; 2], s: L, started: L::Mask) {
        for i in 0..2 {
            if self.present[i] {
                out[i] += L::select(started, self.amplitude[i] * s, L::splat(0.0));
            }
        }
    }
}
