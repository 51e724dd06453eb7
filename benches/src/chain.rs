//! `flexjoint-bench ROUNDS chain [SCENARIO [aba]]`: what a chain costs. The scenario (by default
//! `scenarios/n_joints/seven_joint.toml`, the Franka Panda) is read by the core's chain reader
//! through the C ABI's TOML tree. Timed, interleaved round by round, medians:
//!
//! - one ABA evaluation of the chain (`chain::aba::aba`) at varying states: `STATES` states
//!   (q, q', tau) given by [`state`], the same formula as `benches/pinocchio_aba.cpp`, so that
//!   Pinocchio's ABA is timed at the same states and its q'' can be compared with ours;
//! - one control period of the scenario's closed loop (`ChainLoop::run`, metrics only: RK4 with
//!   the chain's ABA, one controller per joint), the scenario's periods divided out. A scenario
//!   whose run leaves its bounds is timed with every joint on the shared IDA-PBC gains (its
//!   joints' `[joints.controller.idapbc]` tables left out: the same law and work per period),
//!   and the JSON says so and how the scenario's own run ended;
//! - one control period of a chain of one joint that is the paper's one-link plant (Table 2,
//!   proposed controller, both disturbances, Ts = 1e-4 s, 100,000 periods) against the flat
//!   reference loop of the same closed loop (`flat_loop`), measured in the same rounds;
//!
//! then the n-joint batch (`chain::batch::run_chains`, the engine of `simulate_batch`):
//! `BATCH_RUNS` runs of the scenario (each its own initial q, shifted by up to +-10 mrad per
//! joint, the motors with it) on two threads (rayon), metrics only, in scenario-steps (one
//! chain's control period) per second, best and median of its rounds.
//! With `aba` after the scenario, only the ABA is timed (for `benches/run.py`, which alternates
//! it with Pinocchio's); with `period`, only the seven-joint period (for counting its
//! instructions under cachegrind, which the noise of a shared machine does not move). Prints one
//! JSON line.

use std::hint::black_box;
use std::time::Instant;

use flexjoint::scenario::TomlView;
use flexjoint_bench::{flat_loop, Setup};
use flexjoint_core::batch::Control;
use flexjoint_core::chain::aba::aba;
use flexjoint_core::chain::batch::{run_chains, ChainRow};
use flexjoint_core::chain::closed_loop::{ChainLoop, JointLanes};
use flexjoint_core::chain::plant::Transmission;
use flexjoint_core::chain::{Chain, JointSpec, Joints, MAX_JOINTS};
use flexjoint_core::lane::Lane;
use flexjoint_core::run_spec::RunSpec;
use flexjoint_core::schema::joints::{read_chain, ChainScenario};
use flexjoint_core::sensor::SensorParams;
use flexjoint_core::Metrics;

/// The scenario timed when none is given (relative to the checkout's root).
pub const DEFAULT_SCENARIO: &str = "scenarios/n_joints/seven_joint.toml";
/// States of the ABA timing, cycled through.
const STATES: usize = 1000;
/// Passes over the states per round.
const PASSES: usize = 50;
/// Runs of the n-joint batch, and its threads.
const BATCH_RUNS: usize = 1000;
const BATCH_THREADS: usize = 2;

/// State `k` of the ABA timing, joint `i`: q in [-1.2, 1.2] rad, q' in [-1, 1] rad/s, tau in
/// [-5, 5] N m. The same formula is in `benches/pinocchio_aba.cpp`.
pub fn state(k: usize, i: usize) -> (f64, f64, f64) {
    let (k, i) = (k as f64, i as f64);
    (1.2 * (0.7 * k + 1.3 * i).sin(), (0.3 * k + 0.9 * i + 0.5).cos(), 5.0 * (0.11 * k + 2.1 * i + 1.0).sin())
}

/// What `flexjoint-bench ROUNDS chain SCENARIO [PART]` times: everything above, the ABA alone
/// or the scenario's period alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    All,
    Aba,
    Period,
}

impl Part {
    /// The part named by the fourth argument, if any.
    pub fn of(arg: Option<&str>) -> Part {
        match arg {
            None => Part::All,
            Some("aba") => Part::Aba,
            Some("period") => Part::Period,
            Some(other) => panic!("chain's fourth argument is {other:?}; allowed: aba, period, or none"),
        }
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// The scenario's TOML table.
fn table(path: &str) -> toml::Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.parse().unwrap_or_else(|e: toml::de::Error| panic!("{path}: {}", e.message()))
}

/// The chain scenario of a TOML table, read and checked.
pub fn read(table: &toml::Table) -> ChainScenario {
    read_chain(&TomlView(table)).unwrap_or_else(|e| panic!("{e}"))
}

/// The table without the joints' own `[joints.controller.idapbc]` tables: every joint with the
/// shared IDA-PBC gains (the same law, so the same work per period).
fn shared_gains(table: &toml::Table) -> toml::Table {
    let mut table = table.clone();
    if let Some(toml::Value::Array(joints)) = table.get_mut("joints") {
        for joint in joints {
            if let Some(toml::Value::Table(controller)) = joint.get_mut("controller") {
                controller.remove("idapbc");
            }
        }
    }
    table
}

/// The scenario's closed loop, and, if it leaves its bounds before its last period, how (then
/// the loop is the one with the shared gains, [`shared_gains`]).
fn timed_loop(table: &toml::Table) -> (ChainScenario, ChainLoop, Option<String>) {
    let scenario = read(table);
    let closed = closed_loop(&scenario);
    let outcome = closed.run(&mut Metrics::lanes(closed.window_start, closed.model.ts));
    match outcome.divergence {
        None => (scenario, closed, None),
        Some((joint, d)) => {
            let why = format!("joints[{joint}].{} = {:.3e} at t = {} s", d.signal, d.value, d.t);
            let scenario = read(&shared_gains(table));
            let closed = closed_loop(&scenario);
            (scenario, closed, Some(why))
        }
    }
}

/// The closed loop of a scenario.
fn closed_loop(scenario: &ChainScenario) -> ChainLoop {
    ChainLoop::new(scenario.chain, &scenario.transmissions, &scenario.joints).expect("a valid chain scenario")
}

/// The states of the ABA timing for a chain of `n` joints.
fn states(n: usize) -> Vec<[Joints; 3]> {
    (0..STATES)
        .map(|k| {
            let mut x = [[0.0; MAX_JOINTS]; 3];
            for i in 0..n {
                (x[0][i], x[1][i], x[2][i]) = state(k, i);
            }
            x
        })
        .collect()
}

/// Seconds per ABA evaluation over one round (every state, `PASSES` times).
fn time_aba(chain: &Chain, states: &[[Joints; 3]]) -> f64 {
    let t0 = Instant::now();
    for _ in 0..PASSES {
        for [q, dq, tau] in states {
            black_box(aba(black_box(chain), black_box(q), black_box(dq), black_box(tau)));
        }
    }
    t0.elapsed().as_secs_f64() / (PASSES * states.len()) as f64
}

/// Seconds per control period of one run of `closed_loop`, metrics only.
fn time_period(closed_loop: &ChainLoop) -> f64 {
    let t0 = Instant::now();
    let mut metrics = Metrics::lanes(closed_loop.window_start, closed_loop.model.ts);
    let outcome = black_box(closed_loop).run(&mut metrics);
    black_box(&metrics);
    let seconds = t0.elapsed().as_secs_f64();
    assert_eq!((outcome.steps, outcome.divergence), (closed_loop.steps, None), "the timed run completes");
    seconds / outcome.steps as f64
}

/// The paper's one-link closed loop (as the flat reference loop runs it) as a chain of one
/// joint: a pendulum of Table 2's M and mgl (centre of mass at l = 0.1 m along x, gravity along
/// +x: g(q) = mgl sin q).
fn one_joint(setup: &Setup) -> ChainLoop {
    let plant = setup.plant;
    let l = 0.1;
    let mass = plant.mgl / (9.81 * l);
    let izz = plant.m - mass * l * l;
    let joint = JointSpec {
        origin_xyz: [0.0; 3],
        origin_rpy: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        mass,
        com: [l, 0.0, 0.0],
        inertia: [izz, izz, izz, 0.0, 0.0, 0.0],
    };
    let chain = Chain::new(&[joint], [9.81, 0.0, 0.0]).expect("a valid joint");
    let spec = RunSpec {
        plant,
        controller: setup.controller,
        sim: setup.sim,
        disturbances: setup.disturbances,
        window_start: setup.window_start,
        sensor: SensorParams::IDEAL,
        friction: None,
    };
    let transmission = Transmission { k: plant.k, d: plant.d, b: plant.b };
    ChainLoop::new(chain, &[transmission], &[spec]).expect("a valid one-joint loop")
}

/// `runs` copies of `base`, each joint's initial q (and its motor's th) shifted by a few mrad.
fn batch_loops(base: &ChainLoop, runs: usize) -> Vec<ChainLoop> {
    (0..runs)
        .map(|r| {
            let mut run = *base;
            let shift = JointLanes::from_fn(|i| 1e-3 * (((r * 7 + i * 3) % 21) as f64 - 10.0));
            for c in [0, 2] {
                run.x0[c] = JointLanes::from_fn(|i| base.x0[c].lane(i) + if i < base.n() { shift.lane(i) } else { 0.0 });
            }
            run
        })
        .collect()
}

/// Wall seconds and scenario-steps of the batch on the pool, run by the chains' batch engine
/// (`chain::batch::run_chains`, what `simulate_batch` runs).
fn time_batch(pool: &rayon::ThreadPool, loops: &[ChainLoop]) -> (f64, usize) {
    let mut rows = vec![ChainRow::default(); loops.len()];
    let t0 = Instant::now();
    pool.install(|| run_chains(loops, &mut rows, &Control::default()));
    let wall = t0.elapsed().as_secs_f64();
    black_box(&rows);
    assert!(rows.iter().all(|r| r.completed && r.divergence.is_none()), "a batch run diverged");
    (wall, rows.iter().map(|r| r.steps).sum())
}

fn json_list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:.17e}")).collect();
    format!("[{}]", items.join(", "))
}

/// The median of `rounds` rounds of `time` (at least one), after a round that warms caches and
/// the allocator.
fn timed_rounds(rounds: usize, mut time: impl FnMut() -> f64) -> f64 {
    time();
    median((0..rounds.max(1)).map(|_| time()).collect())
}

pub fn main(rounds: usize, path: Option<String>, part: Part) {
    let path = path.unwrap_or_else(|| DEFAULT_SCENARIO.to_string());
    let table = table(&path);
    let scenario = read(&table);
    let chain = scenario.chain;
    let n = chain.n();
    let states = states(n);
    let [q, dq, tau] = &states[0];
    let ddq0 = aba(&chain, q, dq, tau);
    let head = format!("\"scenario\": {path:?}, \"joints\": {n}, \"states\": {STATES}, \"rounds\": {rounds}, \"ddq0\": {}", json_list(&ddq0[..n]));
    if part == Part::Aba {
        let aba_s = timed_rounds(rounds, || time_aba(&chain, &states));
        println!("{{{head}, \"aba_ns\": {:.3}}}", aba_s * 1e9);
        return;
    }
    let (_, seven, diverged) = timed_loop(&table);
    let gains = match &diverged {
        None => "\"gains\": \"the scenario's\"".to_string(),
        Some(why) => format!("\"gains\": \"shared\", \"scenario_diverges\": {why:?}"),
    };
    if part == Part::Period {
        let period_s = timed_rounds(rounds, || time_period(&seven));
        println!("{{{head}, {gains}, \"period_ns\": {:.3}, \"periods\": {}, \"ts\": {:e}}}", period_s * 1e9, seven.steps, seven.model.ts);
        return;
    }
    let setup = Setup::proposed_both(1e-4, 100_000);
    let flat = setup.flat();
    let one = one_joint(&setup);
    let (mut t_aba, mut t_period, mut t_one, mut t_flat, mut one_over_flat) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds + 1 {
        let aba_s = time_aba(&chain, &states);
        let period_s = time_period(&seven);
        let one_s = time_period(&one);
        let t0 = Instant::now();
        black_box(flat_loop(black_box(&flat)));
        let flat_s = t0.elapsed().as_secs_f64() / setup.sim.steps as f64;
        if round > 0 {
            // round 0 warms caches and the allocator
            t_aba.push(aba_s);
            t_period.push(period_s);
            t_one.push(one_s);
            t_flat.push(flat_s);
            one_over_flat.push(one_s / flat_s);
        }
    }
    // The batch, a few rounds (each is 5x10^6 periods of the seven-joint loop).
    let pool = rayon::ThreadPoolBuilder::new().num_threads(BATCH_THREADS).build().expect("a thread pool");
    let loops = batch_loops(&seven, BATCH_RUNS);
    let batch_rounds = rounds.clamp(1, 3);
    let mut walls = Vec::new();
    let mut batch_steps = 0;
    time_batch(&pool, &loops[..BATCH_RUNS / 20]); // warm-up
    for _ in 0..batch_rounds {
        let (wall, steps) = time_batch(&pool, &loops);
        walls.push(wall);
        batch_steps = steps;
    }
    let best = walls.iter().cloned().fold(f64::INFINITY, f64::min);
    let wall = median(walls);
    let period_ns = median(t_period) * 1e9;
    println!(
        "{{{head}, {gains}, \"aba_ns\": {:.3}, \"period_ns\": {period_ns:.3}, \"periods\": {}, \"ts\": {:e}, \"one_joint_ns\": {:.3}, \"flat_ns\": {:.3}, \"one_joint_over_flat\": {:.4}, \"batch_runs\": {BATCH_RUNS}, \"batch_threads\": {BATCH_THREADS}, \"batch_rounds\": {batch_rounds}, \"batch_steps\": {batch_steps}, \"batch_wall_s\": {wall:.4}, \"batch_best_wall_s\": {best:.4}, \"batch_steps_per_s\": {:.1}, \"batch_over_one_thread\": {:.3}}}",
        median(t_aba) * 1e9,
        seven.steps,
        seven.model.ts,
        median(t_one) * 1e9,
        median(t_flat) * 1e9,
        median(one_over_flat),
        batch_steps as f64 / wall,
        batch_steps as f64 / wall * period_ns * 1e-9,
    );
}
