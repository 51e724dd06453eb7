//! `flexjoint-bench`: the Rust side of `make bench`. Times the flat reference loop and the
//! engine (full trajectory log; metrics only) on the paper's closed loop, proposed controller,
//! both disturbances, Ts = 1e-4 s, 100,000 periods, interleaved round by round so that the
//! ratios compare like with like. Prints one JSON object (medians, ns per control period).

use std::hint::black_box;
use std::time::Instant;

use flexjoint_bench::{flat_loop, Setup};
use flexjoint_core::sim::TrajectoryLog;
use flexjoint_core::{run, Controller, Metrics};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(21);
    // For profiling one variant alone: `flexjoint-bench ROUNDS flat|log|metrics`.
    let only = std::env::args().nth(2).unwrap_or_default();
    let on = |name: &str| only.is_empty() || only == name;
    let setup = Setup::proposed_both(1e-4, 100_000);
    let flat = setup.flat();
    let steps = setup.sim.steps as f64;
    let (mut t_flat, mut t_log, mut t_metrics) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds + 1 {
        let t0 = Instant::now();
        if on("flat") {
            black_box(flat_loop(black_box(&flat)));
        }
        let flat_s = t0.elapsed().as_secs_f64();

        let t0 = Instant::now();
        if on("log") {
            let mut controller = Controller::new(black_box(&setup.controller)).unwrap();
            let mut recorder = (Metrics::new(setup.window_start, setup.sim.ts), TrajectoryLog::new(setup.sim.steps, 1));
            black_box(run(&setup.plant, &mut controller, &setup.sim, &setup.disturbances, &mut recorder));
            black_box(&recorder);
        }
        let log_s = t0.elapsed().as_secs_f64();

        let t0 = Instant::now();
        if on("metrics") {
            let mut controller = Controller::new(black_box(&setup.controller)).unwrap();
            let mut metrics = Metrics::new(setup.window_start, setup.sim.ts);
            black_box(run(&setup.plant, &mut controller, &setup.sim, &setup.disturbances, &mut metrics));
            black_box(metrics.summary());
        }
        let metrics_s = t0.elapsed().as_secs_f64();
        if round > 0 {
            // round 0 warms caches and the allocator
            t_flat.push(flat_s);
            t_log.push(log_s);
            t_metrics.push(metrics_s);
        }
    }
    let (flat_s, log_s, metrics_s) = (median(t_flat), median(t_log), median(t_metrics));
    println!(
        "{{\"steps\": {steps}, \"rounds\": {rounds}, \"flat_ns\": {:.3}, \"engine_log_ns\": {:.3}, \"engine_metrics_ns\": {:.3}}}",
        flat_s / steps * 1e9,
        log_s / steps * 1e9,
        metrics_s / steps * 1e9
    );
}
