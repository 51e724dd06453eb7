//! RK4 order of convergence and energy conservation of the plant.

use flexjoint_core::integrate::rk4_step;
use flexjoint_core::PlantParams;
use nalgebra::{Matrix2, Vector2};

/// x' = A x for a damped oscillator; exact solution by the matrix exponential.
fn linear_error(h: f64) -> f64 {
    let a = Matrix2::new(0.0, 1.0, -4.0, -0.3);
    let x0 = Vector2::new(1.0, 0.0);
    let t_end = 2.0;
    let steps = (t_end / h).round() as usize;
    let mut x = [x0[0], x0[1]];
    for k in 0..steps {
        x = rk4_step(|_, x: &[f64; 2]| [x[1], -4.0 * x[0] - 0.3 * x[1]], k as f64 * h, &x, h);
    }
    let exact = (a * t_end).exp() * x0;
    ((x[0] - exact[0]).powi(2) + (x[1] - exact[1]).powi(2)).sqrt()
}

#[test]
fn rk4_converges_with_order_four() {
    let errors: Vec<f64> = [0.04, 0.02, 0.01].iter().map(|&h| linear_error(h)).collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!((order - 4.0).abs() < 0.15, "observed order {order}, errors {errors:?}");
    }
}

#[test]
fn undamped_unforced_plant_conserves_energy() {
    let plant = PlantParams { d: 0.0, ..PlantParams::PAPER };
    let mut x = [0.3, 0.0, 1.2, -0.5];
    let e0 = plant.energy(&x);
    let h = 1e-4;
    let mut worst: f64 = 0.0;
    for k in 0..100_000 {
        x = rk4_step(|_, x| plant.derivative(x, 0.0, 0.0, 0.0), k as f64 * h, &x, h);
        worst = worst.max((plant.energy(&x) - e0).abs() / e0);
    }
    assert!(worst < 1e-9, "relative energy drift {worst:e} over 10 s");
}

#[test]
fn damping_dissipates_energy() {
    let plant = PlantParams::PAPER;
    let mut x = [0.3, 0.0, 1.2, -0.5];
    let h = 1e-4;
    let mut previous = plant.energy(&x);
    for k in 0..20_000 {
        x = rk4_step(|_, x| plant.derivative(x, 0.0, 0.0, 0.0), k as f64 * h, &x, h);
        let e = plant.energy(&x);
        assert!(e <= previous + 1e-12, "energy rose at step {k}: {previous} -> {e}");
        previous = e;
    }
}
