//! The loop's evaluation of the disturbances (T-eq. 19) against `Signal::value`, for one run
//! and side by side with other runs (as a batch does), bit for bit where the sums agree term
//! by term.

use flexjoint_core::disturbance::SharedSines;
use flexjoint_core::lane::{Lane, Wide};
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

/// The values of `shared` in lane 2 of four runs side by side, the others with the same terms
/// scaled (as a batch of one composition steps them).
fn side_by_side(d: &Disturbances, t: f64) -> [f64; 2] {
    let scaled = |k: f64| {
        let scale = |s: &Signal| {
            let terms: Vec<Term> = s.terms().iter().map(|x| Term { amplitude: k * x.amplitude, omega: x.omega * k, ..*x }).collect();
            Signal::new("disturbance.tau_f", &terms).unwrap()
        };
        SharedSines::new(&Disturbances { tau_f: scale(&d.tau_f), tau_ext: scale(&d.tau_ext) })
    };
    let lanes = [scaled(3.0), scaled(0.5), SharedSines::new(d), scaled(-2.0)];
    let wide = SharedSines::<Wide<4>>::stack(|i| &lanes[i]);
    wide.at(t).map(|v| v.lane(2))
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
            assert_eq!(side_by_side(&d, t).map(f64::to_bits), expected, "{d:?} side by side at t = {t}");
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
    let d = Disturbances { tau_f, tau_ext };
    let shared = SharedSines::new(&d);
    assert_eq!(shared.n_sines(), 2);
    for t in times() {
        let [f, e] = shared.at(t);
        assert!((f - tau_f.value(t)).abs() <= 1e-13 * 120.0, "tau_f at t = {t}: {f} vs {}", tau_f.value(t));
        assert!((e - tau_ext.value(t)).abs() <= 1e-13 * 12.0, "tau_ext at t = {t}: {e} vs {}", tau_ext.value(t));
        assert_eq!(side_by_side(&d, t).map(f64::to_bits), [f, e].map(f64::to_bits), "side by side at t = {t}");
    }
    // Before a term's start it contributes nothing.
    assert_eq!(shared.at(0.1), [2.0 + 107.0 * sin(0.5), 10.0 * sin(0.5)]);
}

#[test]
fn runs_side_by_side_need_the_same_kinds_of_terms_not_the_same_values() {
    let one_sine = |amplitude, omega, t0| SharedSines::new(&Disturbances { tau_f: signal(&[sine(amplitude, omega, 0.0, t0)]), tau_ext: Signal::zero() });
    assert_eq!(one_sine(1.0, 5.0, 0.0).shape(), one_sine(9.0, 7.0, 0.1).shape());
    let with_step = SharedSines::new(&Disturbances { tau_f: signal(&[sine(9.0, 5.0, 0.0, 0.0), term(TermKind::Step, 1.0, 0.0, 0.0, 2.0)]), tau_ext: Signal::zero() });
    assert_ne!(one_sine(1.0, 5.0, 0.0).shape(), with_step.shape());
    // One sine shared by both signals is another evaluation than two sines.
    let shared = SharedSines::new(&Disturbances::paper_both());
    let apart = SharedSines::new(&Disturbances { tau_f: signal(&[sine(100.0, 5.0, 0.0, 0.0)]), tau_ext: signal(&[sine(10.0, 6.0, 0.0, 0.0)]) });
    assert_ne!(shared.shape(), apart.shape());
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
