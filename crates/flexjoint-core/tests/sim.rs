//! The sampled-data loop: divergence guard, DOB estimate at steady state, metrics window, a run
//! advanced in pieces.

mod common;

use flexjoint_core::control::{DobInput, DobParams, LinkPd, MotorLaw};
use flexjoint_core::friction::Friction;
use flexjoint_core::sensor::{Sensor, SensorParams};
use flexjoint_core::sim::{advance_with, run_with, RunProgress, TrajectoryLog};
use flexjoint_core::{run, Controller, ControllerConfig, Disturbances, Metrics, MetricsSummary, PlantParams, Signal, SimConfig, SimOutcome, TermKind};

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

/// A plant far stiffer than the controller's model (K = 8e6 N m/rad): the loop's fastest mode is
/// beyond what RK4 at Ts / 2 can follow, and the run blows up with the paper's gains.
fn stiff_plant() -> PlantParams {
    PlantParams { k: 8e6, ..PlantParams::PAPER }
}

#[test]
fn a_diverging_run_stops_and_says_when_and_where() {
    let plant = stiff_plant();
    let mut c = Controller::new(&config(PlantParams::PAPER, DobInput::Command, -10.0)).unwrap();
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

/// What a run leaves behind, as bits: how it ended, every logged column, the metrics.
#[derive(Debug, PartialEq)]
struct RunBits {
    outcome: SimOutcome,
    columns: Vec<Vec<u64>>,
    metrics: [u64; 9],
}

fn bits(outcome: SimOutcome, log: &TrajectoryLog, metrics: &MetricsSummary) -> RunBits {
    let m = metrics;
    RunBits {
        outcome,
        columns: (0..TrajectoryLog::NAMES.len()).map(|c| log.column(c).iter().map(|v| v.to_bits()).collect()).collect(),
        metrics: [m.rms_e, m.max_e, m.iae, m.peak_tau_m, m.tv_tau_m, m.rms_track, m.max_sigma, m.tv_th_d, m.window].map(f64::to_bits),
    }
}

/// A sensor with state of its own (noise generator, delay line, quantiser) and motor friction:
/// what a run in pieces must carry over from one piece to the next.
fn realistic_sensor() -> Sensor {
    Sensor::new(SensorParams { noise_std: [1e-4, 1e-3, 1e-4, 1e-3], counts_per_rev: 4096, delay: 2, seed: 11 }).unwrap()
}

const FRICTION: Friction = Friction { viscous: 0.05, coulomb: 0.5, speed: 0.1 };

/// The run of `plant` in one call of `run_with`.
fn whole(plant: PlantParams, controller: &ControllerConfig, sim: &SimConfig, disturbances: &Disturbances, decimate: usize) -> RunBits {
    let mut c = Controller::new(controller).unwrap();
    let mut recorder = (Metrics::new(2.0, sim.ts), TrajectoryLog::new(sim.steps, decimate));
    let outcome = run_with(&plant, &mut c, sim, disturbances, &mut realistic_sensor(), &FRICTION, &mut recorder);
    bits(outcome, &recorder.1, &recorder.0.summary())
}

/// The same run advanced `piece` periods at a time, then asked to go on once more after the end.
fn in_pieces(plant: PlantParams, controller: &ControllerConfig, sim: &SimConfig, disturbances: &Disturbances, decimate: usize, piece: usize) -> RunBits {
    let mut c = Controller::new(controller).unwrap();
    let mut sensor = realistic_sensor();
    let mut recorder = (Metrics::new(2.0, sim.ts), TrajectoryLog::new(sim.steps, decimate));
    let mut progress = RunProgress::start(sim);
    while !progress.is_finished(sim) {
        let until = progress.periods + piece;
        advance_with(&plant, &mut c, sim, disturbances, &mut sensor, &FRICTION, &mut recorder, &mut progress, until);
        assert!(progress.periods <= until, "advanced past {until}");
    }
    let finished = progress;
    advance_with(&plant, &mut c, sim, disturbances, &mut sensor, &FRICTION, &mut recorder, &mut progress, usize::MAX);
    assert_eq!(progress, finished, "a finished run does not move on");
    bits(progress.outcome(), &recorder.1, &recorder.0.summary())
}

#[test]
fn a_run_advanced_in_pieces_is_the_run_in_one_go_bit_for_bit() {
    let controller = common::proposed(1e-3);
    for substeps in [1, 3] {
        let sim = SimConfig { ts: 1e-3, substeps, steps: 3001, x0: [0.1, 0.0, 0.0, 0.0], max_abs: 1e6 }.validated().unwrap();
        let reference = whole(PlantParams::PAPER, &controller, &sim, &Disturbances::paper_both(), 1);
        assert_eq!(reference.outcome, SimOutcome { steps: 3001, divergence: None });
        for piece in [1, 7, 1000, 3000, 3001, 10_000] {
            for decimate in [1, 4] {
                let expected = if decimate == 1 { &reference } else { &whole(PlantParams::PAPER, &controller, &sim, &Disturbances::paper_both(), decimate) };
                let pieces = in_pieces(PlantParams::PAPER, &controller, &sim, &Disturbances::paper_both(), decimate, piece);
                assert!(pieces == *expected, "substeps {substeps}, pieces of {piece} periods, decimate {decimate}");
            }
        }
    }
}

#[test]
fn a_diverging_run_advanced_in_pieces_stops_where_the_whole_run_stops() {
    // The unstable loop of `a_diverging_run_stops_and_says_when_and_where`.
    let controller = config(PlantParams::PAPER, DobInput::Command, -10.0);
    let sim = sim(100_000);
    let reference = whole(stiff_plant(), &controller, &sim, &Disturbances::default(), 1);
    assert!(reference.outcome.divergence.is_some() && reference.outcome.steps < 100_000);
    for piece in [1, 37, reference.outcome.steps, reference.outcome.steps + 1] {
        assert_eq!(in_pieces(stiff_plant(), &controller, &sim, &Disturbances::default(), 1, piece), reference, "pieces of {piece} periods");
    }
}
