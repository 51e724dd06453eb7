//! Batch rows equal single runs bit for bit, for every block position and group shape.

use flexjoint_core::batch::{run_batch, validate, Control, Overrides, Param, RunRow, RunSpec};
use flexjoint_core::schema::ScenarioSpec;
mod common;

use flexjoint_core::sensor::SensorParams;
use flexjoint_core::{run, Controller, Disturbances, Metrics, PlantParams, Signal, SimConfig, Term, TermKind};

fn sine(field: &'static str, amplitude: f64, omega: f64) -> Signal {
    Signal::new(field, &[Term::sine(amplitude, omega)]).unwrap()
}

fn spec(ts: f64, steps: usize) -> RunSpec {
    RunSpec {
        plant: PlantParams::PAPER,
        controller: common::proposed(ts),
        sim: SimConfig { ts, substeps: 1, steps, x0: [0.0; 4], max_abs: 1e6 },
        disturbances: Disturbances::paper_both(),
        window_start: 0.5,
        sensor: SensorParams::IDEAL,
        friction: None,
    }
}

/// The paper's scenario with both disturbances on a short grid, as the schema builds it, its
/// model frozen (an override of the plant changes the true plant only).
fn scenario(ts: f64, t: f64) -> ScenarioSpec {
    let mut s = ScenarioSpec::default();
    for (path, x) in [("sim.metrics_from", 0.5), ("controller.dob.cutoff", 50.0)] {
        Param::parse(path).unwrap().set(&mut s, x).unwrap();
    }
    (s.sim.ts, s.t) = (ts, t);
    s.disturbances = Disturbances::paper_both();
    s.freeze_model();
    s
}

fn single(s: &RunSpec) -> (flexjoint_core::MetricsSummary, usize) {
    let mut controller = Controller::new(&s.controller).unwrap();
    let mut metrics = Metrics::new(s.window_start, s.sim.ts);
    let outcome = run(&s.plant, &mut controller, &s.sim, &s.disturbances, &mut metrics);
    (metrics.summary(), outcome.steps)
}

fn same(a: &flexjoint_core::MetricsSummary, b: &flexjoint_core::MetricsSummary) -> bool {
    let f = |m: &flexjoint_core::MetricsSummary| {
        [m.rms_e, m.max_e, m.iae, m.peak_tau_m, m.tv_tau_m, m.rms_track, m.max_sigma, m.tv_th_d, m.window].map(f64::to_bits)
    };
    f(a) == f(b)
}

/// Runs `specs` as one batch, checks that every row is its single run bit for bit, returns the rows.
fn rows_are_single_runs(specs: &[RunSpec]) -> Vec<RunRow> {
    let mut rows = vec![RunRow::default(); specs.len()];
    run_batch(specs, &mut rows, &Control::default());
    for (i, (row, s)) in rows.iter().zip(specs).enumerate() {
        let (m, steps) = single(s);
        assert!(row.completed && row.steps == steps && same(&row.metrics, &m), "run {i}");
    }
    rows
}

#[test]
fn override_rows_equal_single_runs() {
    let base = scenario(1e-3, 1.5);
    let k: Vec<f64> = (0..19).map(|i| 60.0 + 5.0 * i as f64).collect();
    let amp: Vec<f64> = (0..19).map(|i| 10.0 * i as f64).collect();
    let params = [Param::parse("plant.K").unwrap(), Param::parse("disturbance.tau_f[0].amplitude").unwrap()];
    let columns = [k.as_slice(), amp.as_slice()];
    let source = Overrides { base, params: &params, columns: &columns };
    validate(&source).unwrap();
    let mut rows = vec![RunRow::default(); 19];
    run_batch(&source, &mut rows, &Control::default());
    for (i, row) in rows.iter().enumerate() {
        let mut s = base.run_spec();
        assert_eq!(s.sim.steps, 1500);
        s.plant.k = k[i];
        s.disturbances.tau_f = sine("disturbance.tau_f", amp[i], 5.0);
        let (m, steps) = single(&s);
        assert!(row.completed && row.steps == steps && same(&row.metrics, &m), "run {i}");
    }
}

#[test]
fn mixed_shapes_and_divergence() {
    // Different time grids and disturbance frequencies in one list: several groups per block.
    let mut specs = Vec::new();
    for i in 0..13 {
        let mut s = spec(if i % 3 == 0 { 1e-3 } else { 5e-4 }, 800 + 100 * (i % 2));
        if i % 4 == 1 {
            s.disturbances.tau_ext = sine("disturbance.tau_ext", 10.0, 7.0);
        }
        if i == 5 {
            s.sim.max_abs = 0.5; // stops early
        }
        specs.push(s);
    }
    let rows = rows_are_single_runs(&specs);
    assert!(rows[5].divergence.is_some() && rows[5].steps < 800);
}

#[test]
fn runs_stopping_inside_a_group_leave_the_others_alone() {
    // One group of 16: run 3 stops at once, run 9 two periods later, both on tau_m; every other
    // row must still be its single run (the group closes ranks around the stopped runs, keeping
    // their torques and states).
    let specs: Vec<RunSpec> = (0..16)
        .map(|i| {
            let mut s = spec(1e-3, 1500);
            s.plant.k = 80.0 + 2.0 * i as f64;
            s.sim.max_abs = match i {
                3 => 0.5,
                9 => 600.0,
                _ => 1e6,
            };
            s
        })
        .collect();
    let rows = rows_are_single_runs(&specs);
    assert_eq!(rows[3].steps, 0);
    assert_eq!(rows[9].steps, 2);
}

#[test]
fn many_term_disturbances_equal_single_runs() {
    // Constants, steps and two sine arguments, one of them in both signals (T-eq. 19): the
    // general evaluation, shared across runs whose amplitudes and step levels differ.
    let terms = |amp: f64, step: f64| {
        [
            Term { kind: TermKind::Constant, amplitude: 2.0, omega: 0.0, phase: 0.0, t0: 0.0, duration: 0.0 },
            Term { kind: TermKind::Sine, amplitude: amp, omega: 5.0, phase: 0.0, t0: 0.0, duration: 0.0 },
            Term { kind: TermKind::Step, amplitude: step, omega: 0.0, phase: 0.0, t0: 0.4, duration: 0.0 },
            Term { kind: TermKind::Sine, amplitude: 3.0, omega: 40.0, phase: 1.0, t0: 0.25, duration: 0.0 },
        ]
    };
    let specs: Vec<RunSpec> = (0..21)
        .map(|i| {
            let mut s = spec(1e-3, 1200);
            s.disturbances.tau_f = Signal::new("disturbance.tau_f", &terms(50.0 + 5.0 * i as f64, -1.0 * i as f64)).unwrap();
            s
        })
        .collect();
    rows_are_single_runs(&specs);
}

#[test]
fn bad_overrides_are_reported_with_their_run() {
    let base = scenario(1e-3, 1.0);
    let params = [Param::parse("plant.K").unwrap()];
    let k = [100.0, 90.0, -1.0];
    let columns = [&k[..]];
    let source = Overrides { base, params: &params, columns: &columns };
    let err = validate(&source).unwrap_err();
    assert_eq!(err.run, 2);
    assert_eq!(err.error.field, "plant.K");
    assert_eq!(source.scenario(2).unwrap_err(), (Some(0), "= -1.0: allowed values are finite numbers > 0".to_string()));
    assert!(Param::parse("sim.Ts").unwrap_err().contains("time grid"));
    assert!(Param::parse("plant.stiffness").unwrap_err().starts_with("unknown key; the numbers of plant are M, mgl, K, D, B"));
    assert_eq!(Param::parse("disturbance.tau_ext.omega").unwrap().path(), "disturbance.tau_ext");
}

#[test]
fn cancelled_batch_leaves_rows_not_completed() {
    let specs = vec![spec(1e-3, 5000); 9];
    let control = Control::default();
    control.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
    let mut rows = vec![RunRow::default(); specs.len()];
    run_batch(&specs, &mut rows, &control);
    assert!(rows.iter().all(|r| !r.completed));
}

/// Every composition the loop knows, each as several runs whose parameters differ: the
/// compositions land in groups of their own (some with fewer runs than a kernel's lanes).
fn every_composition() -> Vec<RunSpec> {
    use flexjoint_core::control::{DobInput, IsmcParams, MotorLaw, Switching};
    use flexjoint_core::friction::Friction;
    let quintic = Signal::new("reference.q_d", &[Term { kind: TermKind::Quintic, amplitude: 1.0, omega: 0.0, phase: 0.0, t0: 0.05, duration: 0.3 }]).unwrap();
    let mut specs = Vec::new();
    for i in 0..40 {
        let mut s = spec(1e-3, 900);
        s.plant.k = 90.0 + i as f64;
        let c = &mut s.controller;
        match i % 10 {
            0 => {}
            1 => c.motor = MotorLaw::Matched { kp: 2e3 + 10.0 * i as f64, r4: 0.5, r5: 0.0 },
            2 => c.ismc = Some(IsmcParams { d_max: 110.0, switching: Switching::Sat { phi: 0.05 + 1e-3 * i as f64 } }),
            3 => c.ismc = Some(IsmcParams { d_max: 0.0, switching: Switching::SuperTwisting { k1: 20.0, k2: 300.0 + i as f64 } }),
            4 => {
                c.dob = None;
                c.gravity_ff = true;
            }
            5 => c.dob.as_mut().unwrap().input = DobInput::Measured,
            6 => {
                // A quintic reference under an actuator limit that clips: the conditioned paths.
                c.reference = quintic;
                c.tau_max = Some(60.0 + i as f64);
                c.motor = MotorLaw::Paper { kp_prime: -2e3, kd: -40.0, kf: -1.0 };
            }
            7 => s.friction = Some(Friction { viscous: 0.5, coulomb: 2.0 + 0.1 * i as f64, speed: 0.05 }),
            8 => {
                s.sensor = SensorParams { noise_std: [1e-4, 1e-3, 1e-4, 1e-3], counts_per_rev: 1 << 14, delay: 1 + i % 3, seed: i as u64 };
                if i >= 20 {
                    // A sensor model and friction together.
                    s.friction = Some(Friction { viscous: 0.3, coulomb: 1.0 + 0.1 * i as f64, speed: 0.05 });
                }
            }
            _ => c.dob.as_mut().unwrap().order = 1 + i % 5,
        }
        specs.push(s);
    }
    specs
}

/// The single run of `s` through the one-run engine, with the sensor and friction the batch has.
fn single_with_everything(s: &RunSpec) -> (flexjoint_core::MetricsSummary, usize) {
    let mut metrics = Metrics::new(s.window_start, s.sim.ts);
    let outcome = flexjoint_core::batch::run_one(s, &mut metrics).unwrap();
    (metrics.summary(), outcome.steps)
}

#[test]
fn every_composition_s_rows_equal_single_runs() {
    let specs = every_composition();
    validate(specs.as_slice()).unwrap();
    let mut rows = vec![RunRow::default(); specs.len()];
    run_batch(specs.as_slice(), &mut rows, &Control::default());
    let mut clipped = false;
    for (i, (row, s)) in rows.iter().zip(&specs).enumerate() {
        let (m, steps) = single_with_everything(s);
        assert!(row.completed && row.steps == steps && same(&row.metrics, &m), "run {i}: {row:?} vs {m:?}");
        clipped |= s.controller.tau_max.is_some_and(|limit| m.peak_tau_m >= limit);
    }
    assert!(clipped, "the actuator limit must clip in some run, or its conditioned path goes untested");
}

#[cfg(feature = "parallel")]
#[test]
fn rows_do_not_depend_on_the_number_of_threads() {
    let specs: Vec<RunSpec> = every_composition().into_iter().cycle().take(300).collect();
    let rows_on = |threads: usize| {
        let mut rows = vec![RunRow::default(); specs.len()];
        flexjoint_core::batch::run_batch_threads(specs.as_slice(), &mut rows, &Control::default(), threads).unwrap();
        rows
    };
    let one = rows_on(1);
    for threads in [2, 4] {
        let rows = rows_on(threads);
        for (i, (a, b)) in one.iter().zip(&rows).enumerate() {
            assert!(a.completed && b.completed && a.steps == b.steps && same(&a.metrics, &b.metrics), "run {i} on {threads} threads");
        }
    }
}
