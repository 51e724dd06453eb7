//! Sensor, friction and actuator models (T-eqs. 40-44), each against its definition.

mod common;

use flexjoint_core::control::{IsmcParams, Switching};
use flexjoint_core::friction::{Friction, MotorFriction, NoFriction};
use flexjoint_core::sensor::{Sense, Sensor, SensorParams};
use flexjoint_core::{Controller, ControllerConfig};

fn sensor(noise_std: [f64; 4], counts_per_rev: u32, delay: usize, seed: u64) -> Sensor {
    Sensor::new(SensorParams { noise_std, counts_per_rev, delay, seed }).unwrap()
}

#[test]
fn noise_has_the_given_standard_deviation_and_is_seeded() {
    let mut s = sensor([0.01, 0.0, 0.02, 0.5], 0, 0, 7);
    let n = 200_000;
    let mut sum = [0.0; 4];
    let mut sum2 = [0.0; 4];
    for _ in 0..n {
        let y = s.measure(&[1.0, 2.0, 3.0, 4.0]);
        for i in 0..4 {
            let d = y[i] - [1.0, 2.0, 3.0, 4.0][i];
            sum[i] += d;
            sum2[i] += d * d;
        }
    }
    for (i, expected) in [0.01, 0.0, 0.02, 0.5].iter().enumerate() {
        let std = (sum2[i] / n as f64 - (sum[i] / n as f64).powi(2)).sqrt();
        assert!((std - expected).abs() <= 0.01 * expected, "channel {i}: std {std}, expected {expected}");
    }
    let first: Vec<_> = (0..5).map(|_| sensor([0.1; 4], 0, 0, 3).measure(&[0.0; 4])).collect();
    assert!(first.windows(2).all(|w| w[0] == w[1]), "same seed, same noise");
    assert_ne!(sensor([0.1; 4], 0, 0, 3).measure(&[0.0; 4]), sensor([0.1; 4], 0, 0, 4).measure(&[0.0; 4]));
    let mut a = sensor([0.1; 4], 0, 0, 9);
    let before = a.measure(&[0.0; 4]);
    a.reset();
    assert_eq!(a.measure(&[0.0; 4]), before, "reset restarts the noise sequence");
}

#[test]
fn encoder_quantises_the_angles_only() {
    let counts = 4096;
    let resolution = 2.0 * std::f64::consts::PI / counts as f64;
    let mut s = sensor([0.0; 4], counts, 0, 0);
    for k in 0..1000 {
        let x = [0.001 * k as f64, 0.37, -0.0007 * k as f64, -1.1];
        let y = s.measure(&x);
        for i in [0, 2] {
            assert!((y[i] - x[i]).abs() <= 0.5 * resolution + 1e-15);
            let counts_read = y[i] / resolution;
            assert!((counts_read - counts_read.round()).abs() < 1e-9);
        }
        assert_eq!((y[1], y[3]), (x[1], x[3]));
    }
}

#[test]
fn delay_returns_the_state_n_periods_ago() {
    let mut s = sensor([0.0; 4], 0, 3, 0);
    let outs: Vec<f64> = (0..10).map(|k| s.measure(&[k as f64, 0.0, 0.0, 0.0])[0]).collect();
    assert_eq!(outs, vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(Sensor::new(SensorParams { delay: 65, ..SensorParams::IDEAL }).unwrap_err().field, "sensor.delay");
}

#[test]
fn friction_is_viscous_plus_smoothed_coulomb() {
    let f = Friction::new(0.2, 3.0, 0.05).unwrap();
    let by_hand = -(0.2 * 0.1 + 3.0 * (0.1_f64 / 0.05).tanh());
    assert!((f.torque(0.1) - by_hand).abs() < 1e-15);
    assert_eq!(f.torque(0.0), 0.0);
    assert!((f.torque(10.0) + 0.2 * 10.0 + 3.0).abs() < 1e-9, "far from 0 the Coulomb part is F_c");
    assert_eq!(Friction::new(0.0, 1.0, 0.0).unwrap_err().field, "friction.speed");
}

#[test]
fn optional_friction_is_the_friction_or_none_at_all() {
    let f = Friction::new(0.2, 3.0, 0.05).unwrap();
    for (tau_f, dth) in [(1.5, 0.1), (-0.0, -2.0), (0.0, 0.0)] {
        assert_eq!(Some(f).added_to(tau_f, dth).to_bits(), f.added_to(tau_f, dth).to_bits());
        assert_eq!(Some(f).torque(dth).to_bits(), f.torque(dth).to_bits());
        assert_eq!(None::<Friction>.torque(dth).to_bits(), 0.0f64.to_bits());
        // None adds nothing, not even 0.0 (which would turn -0.0 into +0.0).
        assert_eq!(None::<Friction>.added_to(tau_f, dth).to_bits(), NoFriction.added_to(tau_f, dth).to_bits());
        assert_eq!(None::<Friction>.added_to(tau_f, dth).to_bits(), tau_f.to_bits());
    }
}

#[test]
fn an_absent_sensor_measures_the_state_itself() {
    let x = [0.1, -0.2, 0.3, -0.0];
    let mut sensors = (Some(sensor([1e-3; 4], 1 << 10, 2, 7)), sensor([1e-3; 4], 1 << 10, 2, 7));
    for _ in 0..5 {
        assert_eq!(sensors.0.measure(&x), sensors.1.measure(&x));
    }
    assert_eq!(None::<Sensor>.measure(&x).map(f64::to_bits), x.map(f64::to_bits));
}

fn config(tau_max: f64) -> ControllerConfig {
    ControllerConfig { ts: 1e-3, tau_max: Some(tau_max), ..common::proposed(1e-3) }
}

#[test]
fn saturation_clamps_and_feeds_the_applied_input_to_the_nominal_model() {
    let mut c = Controller::new(&config(5.0)).unwrap();
    let x = [0.0, 0.0, 0.0, 0.0];
    let out = c.step(0.0, &x);
    assert_eq!(out.tau_m, 5.0, "the step of q_d asks for more than 5 N m");
    // the reduced-motor input the actuator applied: eq. 2 inverted, with tau = 0 here
    let u_applied = 5.0 * 0.11 / 0.55;
    let z4 = 0.0 + 1e-3 * (u_applied - out.u_d - out.tau) / 0.11;
    let next = c.step(1e-3, &[0.0, 0.0, 0.0, 0.2]);
    assert!((next.sigma - (0.2 - z4) / 0.11).abs() < 1e-12, "sigma {} vs {}", next.sigma, (0.2 - z4) / 0.11);
    assert!(next.tau_m.abs() <= 5.0);
    assert_eq!(Controller::new(&config(0.0)).unwrap_err().field, "actuator.tau_max");
}

#[test]
fn super_twisting_is_continuous_and_integrates_its_sign() {
    use flexjoint_core::control::{Ismc, IsmcState};
    let params = IsmcParams { d_max: 0.0, switching: Switching::SuperTwisting { k1: 2.0, k2: 100.0 } };
    let block = Ismc::new(params, 0.11, 1e-3).unwrap();
    let mut state = IsmcState::default();
    assert_eq!(block.switch(&mut state, 0.5).u_d, 0.0, "sigma(t0) = 0, v(t0) = 0");
    block.advance(&mut state, 0.0, 0.0);
    let out = block.switch(&mut state, 0.5 + 0.11 * 0.04); // sigma = 0.04
    assert!((out.sigma - 0.04).abs() < 1e-12);
    assert!((out.u_d - (-2.0 * 0.2 + 0.0)).abs() < 1e-12, "u_d = -k1 sqrt(0.04) + v(=0)");
    block.advance(&mut state, 0.0, 0.0);
    let again = block.switch(&mut state, 0.5 + 0.11 * 0.04);
    assert!((again.u_d - (-2.0 * 0.2 - 1e-3 * 100.0)).abs() < 1e-12, "v decreased by Ts k2");
}
