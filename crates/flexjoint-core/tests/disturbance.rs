//! The loop's evaluation of the disturbances (T-eq. 19) against `Signal::value`, directly and
//! from sines evaluated apart (as a batch does), bit for bit where the sums agree term by term.

use flexjoint_core::disturbance::SharedSines;
use flexjoint_core::math::sin;
use flexjoint_core::{Disturbances, Signal, Term, TermKind};

fn term(kind: TermKind, amplitude: f64, omega: f64, phase: f64, t0: f64) -> Term {
    Term { kind, amplitude, omega, phase, t0, duration: 0.0 }
}

fn sine(amplitude: f64, omega: f64, phase: f64, t0: f64) -> Term {
    term(TermKind::Sine, amplitude, omega, phase, t0)
}

fn signal(terms: &[Term]) -> Signal {
    Signal::new("disturbance.tau_f", terms).unwrap()
}

/// Times over 3 s, off the grid of any term's start, and exactly on the starts used below.
fn times() -> impl Iterator<Item = f64> {
    (0..3000).map(|i| i as f64 * 1.0007e-3).chain([0.0, 0.25, 0.5, 1.0])
}

/// The values from sines evaluated apart, as a batch does.
fn from_sines(shared: &SharedSines, t: f64) -> [f64; 2] {
    shared.values(&shared.sines(t), t)
}

#[test]
fn one_term_per_signal_is_signal_value_bit_for_bit() {
    let cases = [
        (signal(&[sine(100.0, 5.0, 0.0, 0.0)]), signal(&[sine(10.0, 5.0, 0.0, 0.0)])),
        (signal(&[sine(-3.0, 7.0, 0.3, 0.5)]), signal(&[sine(2.0, 7.0, 0.3, 0.5)])),
        (signal(&[sine(1.0, 2.0, 0.0, 0.0)]), signal(&[sine(1.0, 3.0, 0.0, 0.0)])),
        (signal(&[term(TermKind::Step, 4.0, 0.0, 0.0, 1.0)]), Signal::zero()),
        (Signal::zero(), signal(&[term(TermKind::Constant, 5.0, 0.0, 0.0, 0.0)])),
        (Signal::zero(), Signal::zero()),
    ];
    for (tau_f, tau_ext) in cases {
        let d = Disturbances { tau_f, tau_ext };
        let shared = SharedSines::new(&d);
        for t in times() {
            let expected = [tau_f.value(t), tau_ext.value(t)].map(f64::to_bits);
            assert_eq!(shared.at(t).map(f64::to_bits), expected, "{d:?} at t = {t}");
            assert_eq!(from_sines(&shared, t).map(f64::to_bits), expected, "{d:?} from its sines at t = {t}");
        }
    }
}

#[test]
fn same_sine_argument_is_evaluated_once() {
    let paper = Disturbances { tau_f: signal(&[sine(100.0, 5.0, 0.0, 0.0)]), tau_ext: signal(&[sine(10.0, 5.0, 0.0, 0.0)]) };
    assert_eq!(SharedSines::new(&paper).n_sines(), 1);
    let other_phase = Disturbances { tau_f: signal(&[sine(1.0, 5.0, 0.0, 0.0)]), tau_ext: signal(&[sine(1.0, 5.0, 0.1, 0.0)]) };
    assert_eq!(SharedSines::new(&other_phase).n_sines(), 2);
    assert_eq!(SharedSines::new(&Disturbances::default()).n_sines(), 0);
}

#[test]
fn mixed_terms_match_signal_value_to_rounding() {
    let tau_f = signal(&[
        term(TermKind::Constant, 2.0, 0.0, 0.0, 0.0),
        sine(100.0, 5.0, 0.0, 0.0),
        term(TermKind::Step, -1.5, 0.0, 0.0, 0.5),
        sine(3.0, 40.0, 1.0, 0.25),
        sine(7.0, 5.0, 0.0, 0.0),
    ]);
    let tau_ext = signal(&[sine(10.0, 5.0, 0.0, 0.0), sine(-2.0, 40.0, 1.0, 0.25)]);
    let shared = SharedSines::new(&Disturbances { tau_f, tau_ext });
    assert_eq!(shared.n_sines(), 2);
    for t in times() {
        let [f, e] = shared.at(t);
        assert!((f - tau_f.value(t)).abs() <= 1e-13 * 120.0, "tau_f at t = {t}: {f} vs {}", tau_f.value(t));
        assert!((e - tau_ext.value(t)).abs() <= 1e-13 * 12.0, "tau_ext at t = {t}: {e} vs {}", tau_ext.value(t));
        assert_eq!(from_sines(&shared, t).map(f64::to_bits), [f, e].map(f64::to_bits), "from its sines at t = {t}");
    }
    // Before a term's start it contributes nothing.
    assert_eq!(shared.at(0.1), [2.0 + 107.0 * sin(0.5), 10.0 * sin(0.5)]);
}

#[test]
fn sharing_needs_equal_sine_arguments() {
    let a = SharedSines::new(&Disturbances { tau_f: signal(&[sine(1.0, 5.0, 0.0, 0.0)]), tau_ext: Signal::zero() });
    let b = SharedSines::new(&Disturbances { tau_f: signal(&[sine(9.0, 5.0, 0.0, 0.0), term(TermKind::Step, 1.0, 0.0, 0.0, 2.0)]), tau_ext: Signal::zero() });
    let c = SharedSines::new(&Disturbances { tau_f: signal(&[sine(1.0, 5.0, 0.0, 0.1)]), tau_ext: Signal::zero() });
    assert!(a.same_sines(&b));
    assert!(!a.same_sines(&c));
}

#[test]
fn the_papers_disturbances_are_100_and_10_sin_5t() {
    let d = Disturbances::paper_both();
    for t in times() {
        // The loop's own sine, bit for bit (the same in the std and no_std builds) ...
        assert_eq!(d.tau_f.value(t).to_bits(), (100.0 * sin(5.0 * t)).to_bits(), "tau_f at t = {t}");
        assert_eq!(d.tau_ext.value(t).to_bits(), (10.0 * sin(5.0 * t)).to_bits(), "tau_ext at t = {t}");
        // ... which is the platform's sine to within 1 ulp.
        let (ours, platform) = (sin(5.0 * t), (5.0 * t).sin());
        assert!(ours.to_bits().abs_diff(platform.to_bits()) <= 1 || ours == platform, "sin 5t at t = {t}: {ours:e} vs {platform:e}");
    }
}
