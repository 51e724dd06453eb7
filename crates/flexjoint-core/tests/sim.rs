//! The sampled-data loop: divergence guard, DOB estimate at steady state, metrics window.

mod common;

use flexjoint_core::control::{DobInput, DobParams, LinkPd, MotorLaw};
use flexjoint_core::{run, Controller, ControllerConfig, Disturbances, Metrics, PlantParams, Signal, SimConfig, TermKind};

fn constant(field: &'static str, amplitude: f64) -> Signal {
    common::signal(field, TermKind::Constant, amplitude)
}

fn config(model: PlantParams, input: DobInput, kp_prime: f64) -> ControllerConfig {
    ControllerConfig {
        model,
        reference: constant("reference.q_d", 0.5),
        link: LinkPd { kp: 1.0, kd: 0.2 },
        dob: Some(DobParams { order: 2, cutoff: 50.0, input }),
        motor: MotorLaw::Paper { kp_prime, kd: -5.0, kf: -5.0 },
        ..common::proposed(1e-3)
    }
}

fn sim(steps: usize) -> SimConfig {
    SimConfig { ts: 1e-3, substeps: 2, steps, x0: [0.0; 4], max_abs: 1e6 }.validated().unwrap()
}

#[test]
fn measured_input_dob_estimates_the_equivalent_input_disturbance() {
    // Horizontal joint (mgl = 0), constant tau_ext: the disturbance at the motor-angle input is
    // d_eq = tau_ext / K at DC (T-eq. 5); with th as the DOB input dhat converges to d_eq
    // (dhat = Q G_n^-1 [q] - Q [th] = Q [d_eq]).
    let plant = PlantParams { mgl: 0.0, ..PlantParams::PAPER };
    let mut c = Controller::new(&config(plant, DobInput::Measured, -10.0)).unwrap();
    let disturbances = Disturbances { tau_f: Signal::zero(), tau_ext: constant("disturbance.tau_ext", 5.0) };
    let mut last = 0.0;
    struct Last<'a>(&'a mut f64);
    impl flexjoint_core::Recorder for Last<'_> {
        fn record(&mut self, s: &flexjoint_core::Sample) {
            *self.0 = s.out.dhat;
        }
    }
    let outcome = run(&plant, &mut c, &sim(20_000), &disturbances, &mut Last(&mut last));
    assert!(outcome.divergence.is_none());
    assert!((last - 5.0 / 100.0).abs() < 1e-6, "dhat = {last}, expected {}", 5.0 / 100.0);
}

#[test]
fn command_input_dob_removes_static_error() {
    let plant = PlantParams::PAPER;
    let mut c = Controller::new(&config(plant, DobInput::Command, -10.0)).unwrap();
    let mut metrics = Metrics::new(15.0, 1e-3);
    let outcome = run(&plant, &mut c, &sim(20_000), &Disturbances::default(), &mut metrics);
    assert!(outcome.divergence.is_none());
    let m = metrics.summary();
    assert!(m.max_e < 1e-6, "gravity left a static error: max |e| = {}", m.max_e);
    assert!((m.window - 5.0).abs() < 1.5e-3, "window {}", m.window);
}

#[test]
fn a_diverging_run_stops_and_says_when_and_where() {
    // Positive position feedback on the motor: unstable.
    let plant = PlantParams::PAPER;
    let mut c = Controller::new(&config(plant, DobInput::Command, 500.0)).unwrap();
    let mut metrics = Metrics::new(0.0, 1e-3);
    let outcome = run(&plant, &mut c, &sim(100_000), &Disturbances::default(), &mut metrics);
    let d = outcome.divergence.expect("the run should diverge");
    assert!(d.t > 0.0 && d.t < 100.0);
    assert!(["q", "dq", "th", "dth", "tau_m"].contains(&d.signal));
    assert!(!(d.value.abs() <= 1e6));
    assert!(outcome.steps < 100_000, "stopped early");
    assert!((outcome.steps as f64 * 1e-3 - d.t).abs() < 1.5e-3, "t of divergence matches the periods run");
}

#[test]
fn sim_config_names_bad_fields() {
    let bad = SimConfig { ts: 1e-3, substeps: 0, steps: 10, x0: [0.0; 4], max_abs: 1e6 }.validated().unwrap_err();
    assert_eq!(bad.field, "sim.substeps");
    let bad = SimConfig { ts: f64::NAN, substeps: 1, steps: 10, x0: [0.0; 4], max_abs: 1e6 }.validated().unwrap_err();
    assert_eq!(bad.field, "sim.Ts");
}
