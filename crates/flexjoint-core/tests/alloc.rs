//! Neither a controller step nor a simulation step allocates: a counting global allocator
//! (per thread, so parallel tests do not disturb each other) sees no allocation while stepping.
//! Construction (designing the DOB filters, reserving the trajectory log) may allocate.

mod common;
mod counting_alloc;

use counting_alloc::allocations_in;

use flexjoint_core::control::{IsmcParams, Switching};
use flexjoint_core::sensor::{Sensor, SensorParams};
use flexjoint_core::friction::Friction;
use flexjoint_core::sim::{run_with, TrajectoryLog};
use flexjoint_core::{run, Controller, ControllerConfig, Disturbances, FaultPolicy, GuardParams, GuardedController, Metrics, PlantParams, SimConfig};

/// The paper's proposed controller (DOB + IDA-PBC eq. 27 + ISMC), q_d = 1 rad, with a torque limit.
fn proposed(ts: f64, switching: Switching) -> ControllerConfig {
    ControllerConfig { ismc: Some(IsmcParams { d_max: 110.0, switching }), tau_max: Some(500.0), ..common::proposed(ts) }
}

#[test]
fn controller_step_does_not_allocate() {
    for switching in [Switching::Sign, Switching::Sat { phi: 1.0 }, Switching::SuperTwisting { k1: 1.65, k2: 110.0 }] {
        let mut controller = Controller::new(&proposed(1e-4, switching)).unwrap();
        let mut sum = 0.0;
        let n = allocations_in(|| {
            for k in 0..10_000 {
                let t = k as f64 * 1e-4;
                sum += controller.step(t, &[0.9, 0.1, 1.0, -0.2]).tau_m;
            }
        });
        assert!(sum.is_finite());
        assert_eq!(n, 0, "{switching:?}: {n} allocations in 10,000 controller steps");
    }
}

#[test]
fn guarded_steps_do_not_allocate_good_or_bad() {
    let params = GuardParams { policy: FaultPolicy::Ramp, tau_max: Some(500.0), tau_rate_max: Some(1e6), ..GuardParams::DEFAULT };
    let mut controller = GuardedController::new(&proposed(1e-4, Switching::Sign), &params).unwrap();
    let mut sum = 0.0;
    let n = allocations_in(|| {
        for k in 0..10_000 {
            let t = k as f64 * 1e-4;
            let x = if k % 1000 == 999 { [f64::NAN; 4] } else { [0.9, 0.1, 1.0, -0.2] };
            sum += controller.step(t, &x).out.tau_m;
            if k % 1000 == 999 {
                controller.step(t, &[-1e308, 0.0, 1e308, 0.0]);
                controller.reset();
            }
        }
    });
    assert!(sum.is_finite());
    assert_eq!(n, 0, "{n} allocations in 10,000 guarded steps");
}

#[test]
fn simulation_steps_do_not_allocate() {
    let steps = 20_000;
    let sim = SimConfig { ts: 1e-4, substeps: 2, steps, x0: [0.0; 4], max_abs: 1e6 };
    let disturbances = Disturbances::paper_both();
    // Metrics only.
    let mut controller = Controller::new(&proposed(1e-4, Switching::Sign)).unwrap();
    let mut metrics = Metrics::new(0.5, 1e-4);
    let n = allocations_in(|| {
        let outcome = run(&PlantParams::PAPER, &mut controller, &sim, &disturbances, &mut metrics);
        assert_eq!(outcome.steps, steps);
    });
    assert_eq!(n, 0, "{n} allocations in a metrics-only run of {steps} periods");
    // Full trajectory log: its capacity is reserved when it is made, not while recording.
    let mut controller = Controller::new(&proposed(1e-4, Switching::Sign)).unwrap();
    let mut recorder = (Metrics::new(0.5, 1e-4), TrajectoryLog::new(steps, 1));
    let n = allocations_in(|| {
        run(&PlantParams::PAPER, &mut controller, &sim, &disturbances, &mut recorder);
    });
    assert_eq!(n, 0, "{n} allocations in a logged run of {steps} periods");
    assert_eq!(recorder.1.len(), steps);
    // With a noisy, quantised, delayed sensor and motor friction.
    let mut controller = Controller::new(&proposed(1e-4, Switching::Sign)).unwrap();
    let mut sensor = Sensor::new(SensorParams { noise_std: [1e-4, 1e-3, 1e-4, 1e-3], counts_per_rev: 4096, delay: 3, seed: 7 }).unwrap();
    let friction = Friction::new(0.1, 0.5, 0.01).unwrap();
    let mut metrics = Metrics::new(0.5, 1e-4);
    let n = allocations_in(|| {
        run_with(&PlantParams::PAPER, &mut controller, &sim, &disturbances, &mut sensor, &friction, &mut metrics);
    });
    assert_eq!(n, 0, "{n} allocations in a run with sensor and friction");
}

#[test]
fn the_counter_counts() {
    let n = allocations_in(|| {
        let v: Vec<f64> = std::hint::black_box(Vec::with_capacity(10));
        drop(v);
    });
    assert_eq!(n, 1);
}
