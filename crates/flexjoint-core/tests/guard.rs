//! The fault-safe step (control/guard.rs): faults injected in a closed loop, latching and reset,
//! the policies and limits, a good step equal to `Controller::step` bit for bit, block states
//! untouched by a bad step, and finite, limited torques for any input (proptest).

mod common;

use flexjoint_core::integrate::rk4_step;
use flexjoint_core::plant::Dynamics;
use flexjoint_core::{
    ControlOutput, Controller, ControllerConfig, FaultPolicy, FaultStatus, GuardParams, GuardedController, PlantParams, State,
};
use proptest::prelude::*;

const TS: f64 = 1e-3;

fn config() -> ControllerConfig {
    common::proposed(TS)
}

fn guard(policy: FaultPolicy) -> GuardParams {
    GuardParams { policy, ..GuardParams::DEFAULT }
}

/// The plant of Table 2 over one period under the held torque (two RK4 substeps).
fn plant_period(x: &State, tau_m: f64) -> State {
    let rates = PlantParams::PAPER.rates();
    let h = TS / 2.0;
    let x = rk4_step(|_, x| rates.derivative(x, tau_m, 0.0, 0.0), 0.0, x, h);
    rk4_step(|_, x| rates.derivative(x, tau_m, 0.0, 0.0), 0.0, &x, h)
}

fn bits(o: &ControlOutput) -> [u64; 8] {
    [o.q_d, o.th_d, o.tau, o.u0, o.u_d, o.tau_m, o.sigma, o.dhat].map(f64::to_bits)
}

/// A small deterministic generator (xorshift64*), so that the injected periods are reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

#[test]
fn a_good_step_is_the_controller_step_bit_for_bit() {
    let mut plain = Controller::new(&config()).unwrap();
    let mut guarded = GuardedController::new(&config(), &guard(FaultPolicy::Zero)).unwrap();
    let mut x = [0.0; 4];
    for k in 0..3000 {
        let t = k as f64 * TS;
        let expected = plain.step(t, &x);
        let got = guarded.step(t, &x);
        assert_eq!(got.status, FaultStatus::Ok, "period {k}");
        assert_eq!(bits(&got.out), bits(&expected), "period {k}");
        assert_eq!(guarded.controller(), &plain);
        x = plant_period(&x, got.out.tau_m);
    }
    assert!((x[0] - 1.0).abs() < 0.05, "the loop tracks q_d = 1: q = {}", x[0]);
}

#[test]
fn faults_injected_at_random_periods_give_finite_torques_and_the_loop_resumes_after_reset() {
    let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -2e3];
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for policy in [FaultPolicy::Hold, FaultPolicy::Zero, FaultPolicy::Ramp] {
        let params = GuardParams { policy, tau_rate_max: (policy == FaultPolicy::Ramp).then_some(2e6), ..GuardParams::DEFAULT };
        let mut ctrl = GuardedController::new(&config(), &params).unwrap();
        let mut x = [0.0; 4];
        let mut t = 0.0;
        let mut faults = 0;
        for k in 0..20_000 {
            let inject = k < 16_000 && rng.below(500) == 0;
            let mut measured = x;
            if inject {
                measured[rng.below(4) as usize] = bad[rng.below(bad.len() as u64) as usize];
            }
            let before = *ctrl.controller();
            let step = ctrl.step(t, &measured);
            let tau_m = step.out.tau_m;
            assert!(tau_m.is_finite(), "{policy:?} period {k}: tau_m = {tau_m}");
            if inject {
                faults += 1;
                assert_eq!(step.status, FaultStatus::BadMeasurement, "{policy:?} period {k}");
                assert_eq!(ctrl.status(), FaultStatus::BadMeasurement);
                assert_eq!(ctrl.controller(), &before, "a bad measurement leaves the block states");
                // The fault latches: the next (good) measurements are not used.
                let x_next = plant_period(&x, tau_m);
                let latched = ctrl.step(t + TS, &x_next);
                assert_eq!(latched.status, FaultStatus::Latched);
                assert_eq!(ctrl.status(), FaultStatus::BadMeasurement, "status() keeps the cause");
                assert_eq!(ctrl.controller(), &before);
                assert!(latched.out.tau_m.is_finite());
                x = plant_period(&x_next, latched.out.tau_m);
                ctrl.reset();
                assert_eq!(ctrl.status(), FaultStatus::Ok);
                t = 0.0; // after reset the next step is t0, whatever its time
                continue;
            }
            assert_eq!(step.status, FaultStatus::Ok, "{policy:?} period {k}");
            x = plant_period(&x, tau_m);
            t += TS;
        }
        assert!(faults >= 10, "{policy:?}: {faults} faults injected");
        assert!((x[0] - 1.0).abs() < 0.05, "{policy:?}: the loop resumed and tracks q_d = 1: q = {}", x[0]);
    }
}

#[test]
fn a_bad_signal_rolls_the_controller_back() {
    // No bounds on the state: a measurement of finite but huge angles makes tau infinite.
    let params = GuardParams { max_abs_state: [f64::INFINITY; 4], ..guard(FaultPolicy::Hold) };
    let mut ctrl = GuardedController::new(&config(), &params).unwrap();
    let first = ctrl.step(0.0, &[0.1, 0.0, 0.2, 0.0]);
    assert_eq!(first.status, FaultStatus::Ok);
    let before = *ctrl.controller();
    let step = ctrl.step(TS, &[-1e308, 0.0, 1e308, 0.0]);
    assert_eq!(step.status, FaultStatus::BadSignal);
    assert_eq!(ctrl.controller(), &before);
    assert_eq!(step.out, first.out, "Hold: the last good step's signals and torque");
    // An infinite component is a bad measurement even without bounds.
    ctrl.reset();
    assert_eq!(ctrl.step(0.0, &[f64::INFINITY, 0.0, 0.0, 0.0]).status, FaultStatus::BadMeasurement);
}

#[test]
fn times_that_do_not_advance_by_ts_are_bad() {
    let cases: [(f64, FaultStatus); 7] = [
        (TS, FaultStatus::Ok),
        (TS * 1.49, FaultStatus::Ok),
        (TS * 0.51, FaultStatus::Ok),
        (0.0, FaultStatus::BadTime),
        (TS * 1.51, FaultStatus::BadTime),
        (f64::NAN, FaultStatus::BadTime),
        (f64::INFINITY, FaultStatus::BadTime),
    ];
    for (dt, expected) in cases {
        let mut ctrl = GuardedController::new(&config(), &guard(FaultPolicy::Zero)).unwrap();
        assert_eq!(ctrl.step(5.0, &[0.0; 4]).status, FaultStatus::Ok, "the first step sets t0");
        let before = *ctrl.controller();
        let step = ctrl.step(5.0 + dt, &[0.0; 4]);
        assert_eq!(step.status, expected, "dt = {dt}");
        if expected != FaultStatus::Ok {
            assert_eq!(ctrl.controller(), &before);
            assert_eq!(step.out.tau_m, 0.0);
        }
    }
    let mut ctrl = GuardedController::new(&config(), &guard(FaultPolicy::Zero)).unwrap();
    assert_eq!(ctrl.step(f64::NAN, &[0.0; 4]).status, FaultStatus::BadTime, "a first t must be finite");
}

#[test]
fn the_policies_and_limits() {
    let x = [0.0; 4];
    let tau_0 = Controller::new(&config()).unwrap().step(0.0, &x).tau_m;
    assert!(tau_0.abs() > 50.0, "the first torque is large: {tau_0}");
    let nan = [f64::NAN; 4];

    let mut hold = GuardedController::new(&config(), &guard(FaultPolicy::Hold)).unwrap();
    assert_eq!(hold.step(0.0, &x).out.tau_m, tau_0);
    for _ in 0..3 {
        assert_eq!(hold.step(TS, &nan).out.tau_m, tau_0);
    }

    let mut zero = GuardedController::new(&config(), &guard(FaultPolicy::Zero)).unwrap();
    zero.step(0.0, &x);
    assert_eq!(zero.step(TS, &nan).out.tau_m, 0.0);

    // Ramp: towards zero by tau_rate_max Ts a period, from the limited torque.
    let (rate, tau_max) = (1e4, 40.0);
    let params = GuardParams { policy: FaultPolicy::Ramp, tau_rate_max: Some(rate), tau_max: Some(tau_max), ..GuardParams::DEFAULT };
    let mut ramp = GuardedController::new(&config(), &params).unwrap();
    let first = ramp.step(0.0, &x).out.tau_m;
    assert_eq!(first, (rate * TS).copysign(tau_0), "the rate limit holds from zero torque");
    let mut applied = first;
    for k in 1..4 {
        applied = ramp.step(k as f64 * TS, &x).out.tau_m;
    }
    assert_eq!(applied.abs(), tau_max, "the output limit");
    let mut previous = applied;
    for _ in 0..20 {
        let tau = ramp.step(1.0, &nan).out.tau_m;
        assert!(tau.abs() <= previous.abs() && (previous - tau).abs() <= rate * TS * (1.0 + 1e-12));
        previous = tau;
    }
    assert_eq!(previous, 0.0);
}

#[test]
fn bad_guard_parameters_are_refused_by_name() {
    let refused = |params: GuardParams| GuardedController::new(&config(), &params).unwrap_err().field;
    assert_eq!(refused(guard(FaultPolicy::Ramp)), "safety.tau_rate_max");
    assert_eq!(refused(GuardParams { tau_rate_max: Some(-1.0), ..GuardParams::DEFAULT }), "safety.tau_rate_max");
    assert_eq!(refused(GuardParams { max_abs_state: [1.0, 1.0, f64::NAN, 1.0], ..GuardParams::DEFAULT }), "safety.max_th");
    assert_eq!(refused(GuardParams { max_abs_state: [1.0, 0.0, 1.0, 1.0], ..GuardParams::DEFAULT }), "safety.max_dq");
    assert_eq!(refused(GuardParams { time_tolerance: 1.0, ..GuardParams::DEFAULT }), "safety.time_tolerance");
    assert_eq!(refused(GuardParams { time_tolerance: f64::NAN, ..GuardParams::DEFAULT }), "safety.time_tolerance");
    assert_eq!(refused(GuardParams { tau_max: Some(0.0), ..GuardParams::DEFAULT }), "actuator.tau_max");
}

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -2.0..2.0f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(f64::MAX),
        1 => Just(-1e308),
    ]
}

fn policy() -> impl Strategy<Value = FaultPolicy> {
    prop_oneof![Just(FaultPolicy::Hold), Just(FaultPolicy::Zero), Just(FaultPolicy::Ramp)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Whatever the inputs, every torque is finite and within the output and rate limits.
    #[test]
    fn every_torque_is_finite_and_limited(
        policy in policy(),
        unbounded in any::<bool>(),
        tau_max in prop::option::of(1.0..500.0f64),
        rate in prop::option::of(1e2..1e6f64),
        steps in prop::collection::vec((any::<bool>(), number(), [number(), number(), number(), number()]), 1..60),
        resets in prop::collection::vec(any::<bool>(), 60),
    ) {
        let rate = if policy == FaultPolicy::Ramp { rate.or(Some(1e3)) } else { rate };
        let bound = if unbounded { f64::INFINITY } else { 1e3 };
        let params = GuardParams { policy, max_abs_state: [bound; 4], time_tolerance: 0.5, tau_max, tau_rate_max: rate };
        let mut ctrl = GuardedController::new(&config(), &params).unwrap();
        let mut previous = 0.0f64;
        for (k, (on_time, t, x)) in steps.iter().enumerate() {
            // Half the times on the grid, so that steps get past the time check.
            let t = if *on_time { k as f64 * TS } else { *t };
            let tau = ctrl.step(t, x).out.tau_m;
            prop_assert!(tau.is_finite(), "tau_m = {}", tau);
            if let Some(tau_max) = tau_max {
                prop_assert!(tau.abs() <= tau_max, "|{}| > {}", tau, tau_max);
            }
            if let Some(rate) = rate {
                prop_assert!((tau - previous).abs() <= rate * TS * (1.0 + 1e-9), "{} -> {}", previous, tau);
            }
            previous = tau;
            if resets[k] && k % 7 == 0 {
                ctrl.reset();
            }
        }
    }
}
