//! Each block's step against values computed by hand, and their composition.

mod common;

use flexjoint_core::control::{GravityFeedForward, IdaPbc, InertiaReduction, Ismc, IsmcState, IsmcParams, LinkPd, MotorLaw, Switching};
use flexjoint_core::{Controller, ControllerConfig, PlantParams};

const P: PlantParams = PlantParams::PAPER;

fn close(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()), "{a} != {b}");
}

#[test]
fn inertia_reduction_eq2() {
    let block = InertiaReduction::new(0.55, 0.11).unwrap();
    // 5 u + (1 - 5) tau
    close(block.step(2.0, 3.0), 10.0 - 12.0);
    assert_eq!(InertiaReduction::new(0.55, 0.0).unwrap_err().field, "controller.B0");
}

#[test]
fn link_pd_law() {
    let block = LinkPd::new(1.0, 0.2).unwrap();
    close(block.step(1.0, 0.0, 0.4, 0.5), 1.0 + 0.6 - 0.1);
    assert_eq!(LinkPd::new(-1.0, 0.2).unwrap_err().field, "controller.link.kp");
}

#[test]
fn idapbc_printed_law_eq27() {
    let block = IdaPbc::new(MotorLaw::Paper { kp_prime: -10.0, kd: -5.0, kf: -5.0 }, 0.11, &P).unwrap();
    // -5 (-1) - 10 (0.5 - 1) - 5 (0.5 - 0.2)
    close(block.step(1.0, &[0.2, 0.3, 0.5, -1.0]), 5.0 + 5.0 - 1.5);
}

#[test]
fn idapbc_matched_law() {
    let block = IdaPbc::new(MotorLaw::Matched { kp: 10.0, r4: 515.0, r5: 0.1 }, 0.11, &P).unwrap();
    let by_hand = (1.232 - 515.0 * 0.0121) * -1.0 - 2.0 * 1.232 * 0.3 - (1.0 + 0.022) * 10.0 * (0.5 - 1.0)
        - 2.0 * 0.1 * 0.11 * 100.0 * (0.5 - 0.2);
    close(block.step(1.0, &[0.2, 0.3, 0.5, -1.0]), by_hand);
    let bad = IdaPbc::new(MotorLaw::Matched { kp: 0.0, r4: 1.0, r5: 0.0 }, 0.11, &P).unwrap_err();
    assert_eq!(bad.field, "controller.idapbc.Kp");
}

#[test]
fn ismc_starts_on_the_surface_and_switches() {
    let params = IsmcParams { d_max: 110.0, switching: Switching::Sign };
    let block = Ismc::new(params, 0.11, 1e-3).unwrap();
    let mut state = IsmcState::default();
    let first = block.step(&mut state, 2.0, 1.0, 0.5);
    assert_eq!(first.sigma, 0.0, "sigma(t0) = 0");
    assert_eq!(first.u_d, 0.0);
    // z4 = 0.5 + 1e-3 (2 - 1)/0.11
    let second = block.step(&mut state, 2.0, 1.0, 0.52);
    close(second.sigma, (0.52 - (0.5 + 1e-3 / 0.11)) / 0.11);
    assert_eq!(second.u_d, -110.0);
    state.reset();
    assert_eq!(block.step(&mut state, 0.0, 0.0, 3.0).sigma, 0.0, "reset puts the state back on the surface");
}

#[test]
fn ismc_boundary_layer_is_linear_inside() {
    let params = IsmcParams { d_max: 110.0, switching: Switching::Sat { phi: 0.5 } };
    let block = Ismc::new(params, 0.11, 1e-3).unwrap();
    let mut state = IsmcState::default();
    block.step(&mut state, 2.0, 1.0, 0.5);
    let out = block.step(&mut state, 2.0, 1.0, 0.52);
    close(out.u_d, -110.0 * out.sigma / 0.5);
    let bad = Ismc::new(IsmcParams { d_max: 1.0, switching: Switching::Sat { phi: 0.0 } }, 0.11, 1e-3).unwrap_err();
    assert_eq!(bad.field, "controller.ismc.phi");
}

#[test]
fn gravity_feed_forward_is_spring_deflection() {
    close(GravityFeedForward::new(&P).step(1.0), 41.16 * 1.0_f64.sin() / 100.0);
}

fn config(dob: bool, ismc: bool) -> ControllerConfig {
    let base = common::proposed(1e-4);
    ControllerConfig { link: LinkPd { kp: 1.0, kd: 0.2 }, dob: base.dob.filter(|_| dob), ismc: base.ismc.filter(|_| ismc), ..base }
}

#[test]
fn composition_without_dob_and_ismc_is_pd_idapbc_inertia() {
    let mut c = Controller::new(&config(false, false)).unwrap();
    let x = [0.2, 0.3, 0.5, -1.0];
    let out = c.step(0.0, &x);
    let th_d = 1.0 + (1.0 - 0.2) - 0.2 * 0.3;
    let tau = 100.0 * 0.3 + 1.232 * (-1.3);
    let u0 = 5.0 + -10.0 * (0.5 - th_d) - 5.0 * 0.3;
    close(out.th_d, th_d);
    close(out.tau, tau);
    close(out.u0, u0);
    close(out.tau_m, 5.0 * u0 - 4.0 * tau);
    assert_eq!((out.u_d, out.sigma, out.dhat), (0.0, 0.0, 0.0));
}

#[test]
fn dob_starts_at_rest_with_zero_estimate() {
    let mut c = Controller::new(&config(true, true)).unwrap();
    let out = c.step(0.0, &[0.3, 0.0, 0.3, 0.0]);
    assert_eq!(out.sigma, 0.0);
    assert!(out.dhat.abs() < 1e-12, "dhat(t0) = {}", out.dhat);
    close(out.th_d, 1.0 + 0.7);
}

#[test]
fn model_errors_name_the_model_table() {
    let mut cfg = config(true, true);
    cfg.model.k = -1.0;
    assert_eq!(Controller::new(&cfg).unwrap_err().field, "model.K");
}

#[test]
fn quintic_term_is_the_minimum_jerk_move() {
    use flexjoint_core::{Signal, Term, TermKind};
    let term = Term { kind: TermKind::Quintic, amplitude: 2.0, omega: 0.0, phase: 0.0, t0: 1.0, duration: 0.5 };
    let s = Signal::new("reference.q_d", &[term]).unwrap();
    // T-eq. 48 at r = 0, 1/2, 1 and outside the move: 0, A/2, A; velocity 0, 15 A/(8 T), 0.
    assert_eq!((s.value(0.0), s.derivative(0.0)), (0.0, 0.0));
    assert_eq!((s.value(1.0), s.derivative(1.0)), (0.0, 0.0));
    close(s.value(1.25), 1.0);
    close(s.derivative(1.25), 15.0 * 2.0 / (8.0 * 0.5));
    assert_eq!((s.value(1.5), s.derivative(1.5)), (2.0, 0.0));
    assert_eq!((s.value(7.0), s.derivative(7.0)), (2.0, 0.0));
    // the derivative is the value's slope (central differences, error O(h^2))
    for k in 0..50 {
        let t = 1.0 + 0.5 * (k as f64 + 0.5) / 50.0;
        let h = 1e-6;
        let slope = (s.value(t + h) - s.value(t - h)) / (2.0 * h);
        assert!((slope - s.derivative(t)).abs() < 1e-6, "t = {t}: {slope} vs {}", s.derivative(t));
    }
    let no_duration = Term { duration: 0.0, ..term };
    assert_eq!(Signal::new("reference.q_d", &[no_duration]).unwrap_err().field, "reference.q_d");
}

/// The paper's proposed controller with a stiff motor law (|K_p'| = 1e5 N m/rad): a step of
/// q_d asks for about 10^5 N m.
fn stiff(tau_max: Option<f64>) -> ControllerConfig {
    ControllerConfig {
        motor: MotorLaw::Paper { kp_prime: -1e5, kd: -200.0, kf: 0.0 },
        link: LinkPd { kp: 5.0, kd: 0.3 },
        tau_max,
        ..common::proposed(1e-4)
    }
}

#[test]
fn under_the_limit_the_conditioned_step_is_the_unlimited_step() {
    // A limit never reached changes nothing, bit for bit (T-eq. 50 with nothing clipped).
    let mut free = Controller::new(&stiff(None)).unwrap();
    let mut limited = Controller::new(&stiff(Some(1e9))).unwrap();
    for k in 0..2000 {
        let t = k as f64 * 1e-4;
        let x = [0.3 * (7.0 * t).sin(), 0.1, 0.2 * (3.0 * t).cos(), -0.4];
        assert_eq!(free.step(t, &x), limited.step(t, &x), "period {k}");
    }
}

#[test]
fn after_a_clip_the_reference_returns_to_q_d_at_the_reference_rate() {
    let mut c = Controller::new(&stiff(Some(700.0))).unwrap();
    let rest = [0.0; 4];
    let first = c.step(0.0, &rest);
    assert_eq!(first.tau_m, 700.0, "the step clips");
    // At rest, the realisable reference is the one whose link command gives the applied torque:
    // close to q = 0, far from q_d = 1. From there it approaches q_d by 2 rad/s x Ts per period,
    // so th_c (= th_d here, dhat = 0 at rest) stays near the measured angles, not near 6 rad.
    let second = c.step(1e-4, &rest);
    assert!(second.th_d.abs() < 0.01, "th_d {} after a clip", second.th_d);
    assert!(second.tau_m.abs() <= 700.0);
}
