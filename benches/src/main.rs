//! `flexjoint-bench`: the Rust side of `make bench`. Times the flat reference loop and the
//! engine (full trajectory log in a fresh or a reused buffer; metrics only) on the paper's
//! closed loop, proposed controller, both disturbances, Ts = 1e-4 s, 100,000 periods,
//! interleaved round by round so that the ratios compare like with like; then one controller
//! step alone. Prints one JSON object (medians, ns per control period). `flexjoint-bench ROUNDS
//! sine` times the loop's sine instead (`sine.rs`); `flexjoint-bench ROUNDS chain [SCENARIO]`
//! a chain's ABA, closed loop and batch (`chain.rs`); `flexjoint-bench ROUNDS batch [RUNS
//! [TAU_MAX]]` the batch engine alone.

use std::hint::black_box;
use std::time::Instant;

mod chain;
mod sine;

use flexjoint_bench::{flat_loop, flat_loop_into, Setup};
use flexjoint_core::sim::TrajectoryLog;
use flexjoint_core::{run, Controller, Metrics};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(21);
    // For profiling one variant alone: `flexjoint-bench ROUNDS flat|flat_log|log|metrics|reused`.
    let only = std::env::args().nth(2).unwrap_or_default();
    let on = |name: &str| only.is_empty() || only == name;
    if only == "sine" {
        sine::main(rounds);
        return;
    }
    if only == "chain" {
        // `flexjoint-bench ROUNDS chain [SCENARIO [aba|period]]` (`chain.rs`).
        let part = chain::Part::of(std::env::args().nth(4).as_deref());
        chain::main(rounds, std::env::args().nth(3), part);
        return;
    }
    if only == "batch" {
        // Profiling aid: the batch engine alone, 2,000 runs (or the third argument) of 10 s at
        // Ts = 1e-3 s, plant.K varied, with an actuator limit if a fourth argument gives it
        // (`actuator.tau_max`, N m).
        // proposed_both through the scenario schema (its defaults are the paper's), model frozen.
        let mut base = flexjoint_core::schema::ScenarioSpec::default();
        (base.sim.ts, base.t) = (1e-3, 10.0);
        base.disturbances = flexjoint_core::Disturbances::paper_both();
        base.controller.tau_max = std::env::args().nth(4).map(|a| a.parse().expect("batch's fourth argument: actuator.tau_max in N m"));
        base.freeze_model();
        let runs: usize = std::env::args().nth(3).and_then(|a| a.parse().ok()).unwrap_or(2000);
        let k: Vec<f64> = (0..runs).map(|i| 80.0 + 0.02 * i as f64).collect();
        let params = [flexjoint_core::batch::Param::parse("plant.K").unwrap()];
        let columns = [k.as_slice()];
        let source = flexjoint_core::batch::Overrides { base, params: &params, columns: &columns };
        // A bad argument would leave every run unbuilt, and the timing of nothing.
        flexjoint_core::batch::validate(&source).unwrap_or_else(|e| panic!("batch run {}: {}", e.run, e.error));
        let mut best_ns = [0.0; 2];
        for threads in [1, 2] {
            let mut best = f64::INFINITY;
            for _ in 0..rounds {
                let mut rows = vec![flexjoint_core::batch::RunRow::default(); k.len()];
                let t0 = Instant::now();
                flexjoint_core::batch::run_batch_threads(&source, &mut rows, &Default::default(), threads).unwrap();
                best = best.min(t0.elapsed().as_secs_f64());
            }
            best_ns[threads - 1] = best / (k.len() as f64 * 1e4) * 1e9;
            println!("batch {threads} thread(s): {:.1} ns per scenario-step (best of {rounds})", best_ns[threads - 1]);
        }
        println!("{{\"runs\": {runs}, \"rounds\": {rounds}, \"batch_1_ns\": {:.3}, \"batch_2_ns\": {:.3}}}", best_ns[0], best_ns[1]);
        return;
    }
    let setup = Setup::proposed_both(1e-4, 100_000);
    let flat = setup.flat();
    let steps = setup.sim.steps as f64;
    let (mut t_flat, mut t_flat_log, mut t_log, mut t_metrics, mut t_reused) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut reused = (Metrics::new(setup.window_start, setup.sim.ts), TrajectoryLog::new(setup.sim.steps, 1));
    // The flat loop's rows, into one reused buffer (row-major, as a hand-written loop would).
    let mut flat_rows = vec![0.0; 13 * setup.sim.steps];
    for round in 0..rounds + 1 {
        let t0 = Instant::now();
        if on("flat") {
            black_box(flat_loop(black_box(&flat)));
        }
        let flat_s = t0.elapsed().as_secs_f64();

        let t0 = Instant::now();
        if on("flat_log") {
            black_box(flat_loop_into(black_box(&flat), &mut flat_rows));
            black_box(&flat_rows);
        }
        let flat_log_s = t0.elapsed().as_secs_f64();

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

        let t0 = Instant::now();
        if on("reused") {
            // The log's buffers kept from the previous run (capacity stays reserved).
            let mut controller = Controller::new(black_box(&setup.controller)).unwrap();
            reused.0 = Metrics::new(setup.window_start, setup.sim.ts);
            reused.1.clear();
            black_box(run(&setup.plant, &mut controller, &setup.sim, &setup.disturbances, &mut reused));
            black_box(&reused);
        }
        let reused_s = t0.elapsed().as_secs_f64();
        if round > 0 {
            // round 0 warms caches and the allocator
            t_flat.push(flat_s);
            t_flat_log.push(flat_log_s);
            t_log.push(log_s);
            t_metrics.push(metrics_s);
            t_reused.push(reused_s);
        }
    }
    let (flat_s, flat_log_s, log_s, metrics_s, reused_s) =
        (median(t_flat), median(t_flat_log), median(t_log), median(t_metrics), median(t_reused));
    // One controller step alone (no plant), state evolving, measurement near the set point.
    let mut controller = Controller::new(&setup.controller).unwrap();
    let n_ctrl = 2_000_000;
    let mut t_ctrl = Vec::new();
    for _ in 0..7 {
        let t0 = Instant::now();
        for k in 0..n_ctrl {
            let t = k as f64 * 1e-4;
            black_box(controller.step(black_box(t), black_box(&[0.98, 0.01, 1.05, -0.02])));
        }
        t_ctrl.push(t0.elapsed().as_secs_f64() / n_ctrl as f64);
    }
    println!(
        "{{\"steps\": {steps}, \"rounds\": {rounds}, \"flat_ns\": {:.3}, \"flat_log_ns\": {:.3}, \"engine_log_ns\": {:.3}, \"engine_log_reused_ns\": {:.3}, \"engine_metrics_ns\": {:.3}, \"controller_step_ns\": {:.3}}}",
        flat_s / steps * 1e9,
        flat_log_s / steps * 1e9,
        log_s / steps * 1e9,
        reused_s / steps * 1e9,
        metrics_s / steps * 1e9,
        median(t_ctrl) * 1e9
    );
}
