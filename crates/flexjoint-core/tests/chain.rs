//! The chain's rigid-body algorithms against each other and against analytic results; against
//! Pinocchio in tests/test_chain_dynamics.py.

use flexjoint_core::chain::aba::aba;
use flexjoint_core::chain::crba::crba;
use flexjoint_core::chain::plant::{ChainPlant, Transmission};
use flexjoint_core::chain::rnea::{bias, gravity, rnea};
use flexjoint_core::chain::{Chain, JointSpec, MAX_JOINTS};
use flexjoint_core::integrate::{rk4_step_inputs, RightHandSide};
use flexjoint_core::lane::Wide;
use flexjoint_core::plant::{Dynamics, PlantParams};
use rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

struct Draw(Xoshiro256PlusPlus);

impl Draw {
    fn new(seed: u64) -> Self {
        Draw(Xoshiro256PlusPlus::seed_from_u64(seed))
    }
    /// Uniform in [lo, hi).
    fn in_range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn three(&mut self, lo: f64, hi: f64) -> [f64; 3] {
        [self.in_range(lo, hi), self.in_range(lo, hi), self.in_range(lo, hi)]
    }
    /// A random joint: any axis and origin, a positive-definite inertia (diagonally dominant).
    fn joint(&mut self) -> JointSpec {
        let off = self.three(-0.05, 0.05);
        let diag = self.three(0.2, 1.0);
        JointSpec {
            origin_xyz: self.three(-0.5, 0.5),
            origin_rpy: self.three(-3.0, 3.0),
            axis: self.three(-1.0, 1.0),
            mass: self.in_range(0.1, 10.0),
            com: self.three(-0.3, 0.3),
            inertia: [diag[0], diag[1], diag[2], off[0], off[1], off[2]],
        }
    }
    fn chain(&mut self, n: usize) -> Chain {
        let joints: Vec<JointSpec> = (0..n).map(|_| self.joint()).collect();
        Chain::new(&joints, [0.0, 0.0, -9.81]).unwrap()
    }
    fn joints(&mut self, n: usize, scale: f64) -> [f64; MAX_JOINTS] {
        let mut out = [0.0; MAX_JOINTS];
        for x in out.iter_mut().take(n) {
            *x = self.in_range(-scale, scale);
        }
        out
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// max |a - b| / max |b|.
fn relative(a: &[f64], b: &[f64]) -> f64 {
    let diff: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    max_abs(&diff) / max_abs(b).max(1e-300)
}

fn times(m: &[[f64; MAX_JOINTS]; MAX_JOINTS], v: &[f64; MAX_JOINTS]) -> [f64; MAX_JOINTS] {
    core::array::from_fn(|i| (0..MAX_JOINTS).map(|j| m[i][j] * v[j]).sum())
}

#[test]
fn the_three_algorithms_agree_on_random_chains() {
    let mut draw = Draw::new(7);
    for n in 1..=MAX_JOINTS {
        for _ in 0..20 {
            let chain = draw.chain(n);
            let (q, dq, ddq) = (draw.joints(n, 3.0), draw.joints(n, 2.0), draw.joints(n, 5.0));
            let m = crba(&chain, &q);
            let tau = rnea(&chain, &q, &dq, &ddq);
            // RNEA = M ddq + bias, with M from CRBA.
            let mut assembled = times(&m, &ddq);
            for (a, b) in assembled.iter_mut().zip(bias(&chain, &q, &dq)) {
                *a += b;
            }
            assert!(relative(&assembled, &tau) < 1e-12, "n = {n}: {}", relative(&assembled, &tau));
            // ABA inverts RNEA.
            let back = aba(&chain, &q, &dq, &tau);
            assert!(relative(&back[..n], &ddq[..n]) < 1e-10, "n = {n}: {}", relative(&back, &ddq));
            // M is symmetric, positive on the diagonal, zero past n.
            for i in 0..MAX_JOINTS {
                for j in 0..MAX_JOINTS {
                    assert_eq!(m[i][j], m[j][i]);
                    if i >= n || j >= n {
                        assert_eq!(m[i][j], 0.0);
                    }
                }
                assert!(i >= n || m[i][i] > 0.0);
            }
        }
    }
}

/// A joint as most robot descriptions give them: origin turned by multiples of 90 degrees (rpy
/// in floating point, cos(pi/2) = 6e-17), axis along a signed coordinate axis.
fn right_angled(draw: &mut Draw) -> JointSpec {
    let quarter = |draw: &mut Draw| (draw.in_range(-2.0, 2.0).floor()) * core::f64::consts::FRAC_PI_2;
    let mut axis = [0.0; 3];
    axis[(draw.in_range(0.0, 3.0) as usize).min(2)] = if draw.in_range(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
    JointSpec { origin_rpy: [quarter(draw), quarter(draw), quarter(draw)], axis, ..draw.joint() }
}

#[test]
fn chains_turned_by_right_angles_take_the_signed_path_and_agree_with_rnea() {
    let mut draw = Draw::new(11);
    for n in 1..=MAX_JOINTS {
        for _ in 0..20 {
            let joints: Vec<JointSpec> = (0..n).map(|_| right_angled(&mut draw)).collect();
            let chain = Chain::new(&joints, [0.0, 0.0, -9.81]).unwrap();
            assert!(chain.signed(), "n = {n}: {joints:?}");
            let (q, dq, ddq) = (draw.joints(n, 3.0), draw.joints(n, 2.0), draw.joints(n, 5.0));
            // RNEA runs in the URDF frames with nalgebra's general products: an independent path.
            let tau = rnea(&chain, &q, &dq, &ddq);
            let back = aba(&chain, &q, &dq, &tau);
            assert!(relative(&back[..n], &ddq[..n]) < 1e-10, "n = {n}: {}", relative(&back, &ddq));
        }
    }
    // A turn that is not a right angle anywhere in the chain: the general path.
    let mut joints: Vec<JointSpec> = (0..3).map(|_| right_angled(&mut draw)).collect();
    assert!(Chain::new(&joints, [0.0; 3]).unwrap().signed());
    joints[1].origin_rpy[0] += 1e-3;
    assert!(!Chain::new(&joints, [0.0; 3]).unwrap().signed());
}

/// A pendulum hanging along +x under gravity along +x, turning about z: M = izz + m l^2 and
/// g(q) = m g l sin q, the one-link plant of eq. 1.
fn pendulum(mass: f64, l: f64, izz: f64) -> Chain {
    let joint = JointSpec {
        origin_xyz: [0.0; 3],
        origin_rpy: [0.0; 3],
        axis: [0.0, 0.0, 1.0],
        mass,
        com: [l, 0.0, 0.0],
        inertia: [0.3, 0.4, izz, 0.0, 0.0, 0.0],
    };
    Chain::new(&[joint], [9.81, 0.0, 0.0]).unwrap()
}

#[test]
fn one_joint_is_the_one_link_plant_of_eq_1() {
    let (mass, l, izz) = (4.2, 0.9, 0.0012);
    let chain = pendulum(mass, l, izz);
    let table2 = PlantParams { m: izz + mass * l * l, mgl: mass * 9.81 * l, ..PlantParams::PAPER };
    let t = Transmission { k: table2.k, d: table2.d, b: table2.b };
    let plant = ChainPlant::<f64>::new(chain, &[t]).unwrap();
    let mut draw = Draw::new(3);
    for _ in 0..200 {
        let x = draw.three(-3.0, 3.0);
        let x = [x[0], x[1], x[2], draw.in_range(-5.0, 5.0)];
        let (tau_m, tau_f, tau_ext) = (draw.in_range(-50.0, 50.0), draw.in_range(-100.0, 100.0), draw.in_range(-10.0, 10.0));
        let ours = plant.derivative(&x, tau_m, tau_f, tau_ext);
        let eq1 = table2.derivative(&x, tau_m, tau_f, tau_ext);
        assert!(relative(&ours, &eq1) < 1e-13, "{ours:?} vs {eq1:?}");
        assert!((gravity(&chain, &[x[0]])[0] - table2.gravity(x[0])).abs() < 1e-12 * table2.mgl);
        assert!((crba(&chain, &[x[0]])[0][0] - table2.m).abs() < 1e-15);
    }
}

/// The chain with no torque at all.
struct Free(ChainPlant<Wide<8>>);

impl RightHandSide<Wide<8>, 4> for Free {
    type Input = ();
    fn input(&self, _: usize) {}
    fn rates(&self, _: &(), x: &[Wide<8>; 4]) -> [Wide<8>; 4] {
        let zero = Wide([0.0; 8]);
        self.0.derivative(x, zero, zero, zero)
    }
}

#[test]
fn an_undamped_chain_without_torque_keeps_its_energy() {
    let mut draw = Draw::new(11);
    for n in [2, 7] {
        let chain = draw.chain(n);
        let transmissions: Vec<Transmission> = (0..n).map(|_| Transmission { k: draw.in_range(50.0, 200.0), d: 0.0, b: draw.in_range(0.1, 1.0) }).collect();
        // The joints side by side as the lanes of one Wide<8>.
        let plant = ChainPlant::<Wide<8>>::new(chain, &transmissions).unwrap();
        let lanes = |v: [f64; MAX_JOINTS]| Wide(v);
        let mut x = [lanes(draw.joints(n, 1.0)), lanes(draw.joints(n, 1.0)), lanes(draw.joints(n, 1.0)), lanes(draw.joints(n, 1.0))];
        let e0 = plant.energy(&x);
        let free = Free(plant);
        for _ in 0..5000 {
            x = rk4_step_inputs(&free, &x, 1e-4);
        }
        let drift = (plant.energy(&x) - e0).abs() / e0.abs();
        assert!(drift < 1e-8, "n = {n}: relative energy drift {drift:e} over 0.5 s");
    }
}

#[test]
fn errors_name_the_joint_and_the_field() {
    let mut draw = Draw::new(5);
    let mut joints: Vec<JointSpec> = (0..3).map(|_| draw.joint()).collect();
    joints[2].mass = -1.0;
    let error = Chain::new(&joints, [0.0, 0.0, -9.81]).unwrap_err();
    assert_eq!(error.to_string(), "joints[2].mass = -1: allowed values are finite and > 0");
    joints[2].mass = 1.0;
    joints[1].axis = [0.0; 3];
    assert!(Chain::new(&joints, [0.0, 0.0, -9.81]).unwrap_err().to_string().starts_with("joints[1].axis = 0"));
    joints[1].axis = [0.0, 0.0, 2.0];
    joints[0].inertia = [1.0, 1.0, -1.0, 0.0, 0.0, 0.0];
    assert!(Chain::new(&joints, [0.0, 0.0, -9.81]).unwrap_err().to_string().starts_with("joints[0].inertia = -1"));
    joints[0].inertia = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
    let chain = Chain::new(&joints, [0.0, 0.0, -9.81]).unwrap();
    let bad = [Transmission { k: 1.0, d: 0.0, b: 1.0 }, Transmission { k: 1.0, d: -0.5, b: 1.0 }, Transmission { k: 1.0, d: 0.0, b: 1.0 }];
    let error = ChainPlant::<Wide<8>>::new(chain, &bad).unwrap_err();
    assert_eq!(error.to_string(), "joints[1].D = -0.5: allowed values are finite and >= 0");
}

/// The paper's proposed controller, both disturbances, q_d = 1 rad, on one joint: the run's
/// spec for the one-link loop and for a chain of that one joint.
fn paper_run(plant: PlantParams, steps: usize) -> flexjoint_core::run_spec::RunSpec {
    use flexjoint_core::sim::{Disturbances, SimConfig};
    let mut controller = flexjoint_core::ControllerConfig::paper_proposed(1e-3);
    controller.model = plant;
    flexjoint_core::run_spec::RunSpec {
        plant,
        controller,
        sim: SimConfig { ts: 1e-3, substeps: 1, steps, x0: [0.0; 4], max_abs: 1e6 },
        disturbances: Disturbances::paper_both(),
        window_start: 0.5,
        sensor: flexjoint_core::sensor::SensorParams::IDEAL,
        friction: None,
    }
}

#[test]
fn a_chain_of_one_joint_runs_the_one_link_closed_loop() {
    use flexjoint_core::chain::closed_loop::ChainLoop;
    use flexjoint_core::chain::log::JointsLog;
    use flexjoint_core::sim::TrajectoryLog;
    let (mass, l, izz) = (4.2, 0.3, 0.0012);
    let chain = pendulum(mass, l, izz);
    let plant = PlantParams { m: crba(&chain, &[0.0])[0][0], mgl: mass * 9.81 * l, k: 100.0, d: 1.232, b: 0.55 };
    let steps = 3000;
    let spec = paper_run(plant, steps);
    let mut one_link = TrajectoryLog::new(steps, 1);
    let outcome = flexjoint_core::batch::run_one(&spec, &mut one_link).unwrap();
    assert_eq!((outcome.steps, outcome.divergence), (steps, None));
    let closed_loop = ChainLoop::new(chain, &[Transmission { k: plant.k, d: plant.d, b: plant.b }], &[spec]).unwrap();
    let mut log = JointsLog::new(1, steps, 1);
    let chain_outcome = closed_loop.run(&mut log);
    assert_eq!((chain_outcome.steps, chain_outcome.divergence), (steps, None));
    let names = log.names();
    let columns = log.into_columns();
    for (c, name) in TrajectoryLog::NAMES.iter().enumerate() {
        let expected = if c == 0 { "t".to_string() } else { format!("{name}[0]") };
        assert_eq!(names[c], expected);
        let worst = one_link.column(c).iter().zip(&columns[c]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let scale = max_abs(one_link.column(c)).max(1.0);
        // ABA and eq. 1 round differently; the switching ISMC amplifies nothing within 3 s.
        assert!(worst <= 1e-9 * scale, "{name}: {worst:e} (scale {scale})");
    }
}

/// A pendulum of one joint and the paper's controller on it, 3 s at Ts = 1e-3 s.
fn pendulum_run() -> (Chain, PlantParams, flexjoint_core::run_spec::RunSpec) {
    let (mass, l, izz) = (4.2, 0.3, 0.0012);
    let chain = pendulum(mass, l, izz);
    let plant = PlantParams { m: crba(&chain, &[0.0])[0][0], mgl: mass * 9.81 * l, k: 100.0, d: 1.232, b: 0.55 };
    (chain, plant, paper_run(plant, 3000))
}

/// Runs `spec` as the one-link loop and as a chain of that one joint; returns both metrics.
fn one_link_and_chain(chain: Chain, plant: PlantParams, spec: flexjoint_core::run_spec::RunSpec) -> ([f64; 9], [f64; 9]) {
    use flexjoint_core::chain::closed_loop::ChainLoop;
    use flexjoint_core::Metrics;
    let mut one_link = Metrics::new(spec.window_start, spec.sim.ts);
    flexjoint_core::batch::run_one(&spec, &mut one_link).unwrap();
    let closed_loop = ChainLoop::new(chain, &[Transmission { k: plant.k, d: plant.d, b: plant.b }], &[spec]).unwrap();
    let mut metrics = Metrics::lanes(closed_loop.window_start, closed_loop.model.ts);
    assert_eq!(closed_loop.run(&mut metrics).divergence, None);
    (one_link.summary().values(), metrics.lane(0).summary().values())
}

#[test]
fn a_chain_of_one_joint_with_motor_friction_runs_the_one_link_closed_loop() {
    use flexjoint_core::Metrics;
    let (chain, plant, mut spec) = pendulum_run();
    spec.friction = Some(flexjoint_core::friction::Friction::new(0.8, 3.0, 0.05).unwrap());
    let (a, b) = one_link_and_chain(chain, plant, spec);
    for (name, (a, b)) in flexjoint_core::metrics::METRIC_NAMES.iter().zip(a.iter().zip(&b)) {
        assert!((a - b).abs() <= 1e-9 * a.abs().max(1e-3), "{name}: {a} against {b}");
    }
    // Friction acts: without it the run differs.
    spec.friction = None;
    let mut frictionless = Metrics::new(spec.window_start, spec.sim.ts);
    flexjoint_core::batch::run_one(&spec, &mut frictionless).unwrap();
    assert!((frictionless.summary().values()[0] - a[0]).abs() > 1e-6 * a[0]);
}

#[test]
fn a_chain_of_one_joint_with_a_sensor_runs_the_one_link_closed_loop() {
    use flexjoint_core::Metrics;
    let (chain, plant, mut spec) = pendulum_run();
    // IDA-PBC and the DOB without the switching ISMC, whose sign a rounding could flip.
    spec.controller.ismc = None;
    spec.sensor = flexjoint_core::sensor::SensorParams { noise_std: [1e-4, 1e-3, 1e-4, 1e-3], counts_per_rev: 1 << 16, delay: 2, seed: 7 };
    let (a, b) = one_link_and_chain(chain, plant, spec);
    for (name, (a, b)) in flexjoint_core::metrics::METRIC_NAMES.iter().zip(a.iter().zip(&b)) {
        assert!((a - b).abs() <= 1e-7 * a.abs().max(1e-3), "{name}: {a} against {b}");
    }
    // The sensor acts: exact measurements give another run.
    spec.sensor = flexjoint_core::sensor::SensorParams::IDEAL;
    let mut exact = Metrics::new(spec.window_start, spec.sim.ts);
    flexjoint_core::batch::run_one(&spec, &mut exact).unwrap();
    assert!((exact.summary().values()[0] - a[0]).abs() > 1e-6 * a[0]);
}

#[test]
fn each_joints_noise_has_its_own_seed() {
    use flexjoint_core::chain::sensors::joint_seed;
    assert_eq!(joint_seed(7, 0), 7);
    let seeds: std::collections::BTreeSet<u64> = (0..MAX_JOINTS).map(|j| joint_seed(7, j)).collect();
    assert_eq!(seeds.len(), MAX_JOINTS);
}

#[test]
fn a_diverging_joint_stops_the_whole_chain_and_is_named() {
    use flexjoint_core::chain::closed_loop::ChainLoop;
    let mut draw = Draw::new(13);
    let chain = draw.chain(3);
    let transmissions = [Transmission { k: 100.0, d: 1.232, b: 0.55 }; 3];
    let mut specs = [paper_run(PlantParams::PAPER, 2000); 3];
    // Joint 1's divergence limit is below what its motor needs at once.
    specs[1].sim.max_abs = 1e-3;
    let mut metrics = flexjoint_core::Metrics::lanes(Wide([0.0; 8]), 1e-3);
    let outcome = ChainLoop::new(chain, &transmissions, &specs).unwrap().run(&mut metrics);
    let (joint, divergence) = outcome.divergence.expect("joint 1 leaves its bounds");
    assert_eq!(joint, 1);
    assert!(outcome.steps < 2000);
    assert!(divergence.value.abs() > 1e-3, "{divergence:?}");
}

/// Three random joints, each its own gains and nominal model, under the paper's controller.
fn three_joint_loop(steps: usize) -> (flexjoint_core::chain::closed_loop::ChainLoop, [flexjoint_core::run_spec::RunSpec; 3]) {
    use flexjoint_core::chain::closed_loop::ChainLoop;
    let mut draw = Draw::new(21);
    let chain = draw.chain(3);
    let transmissions = [Transmission { k: 100.0, d: 1.232, b: 0.55 }, Transmission { k: 150.0, d: 1.0, b: 0.4 }, Transmission { k: 80.0, d: 1.5, b: 0.6 }];
    let m = crba(&chain, &[0.0; 3]);
    let specs: [_; 3] = core::array::from_fn(|i| {
        let t = transmissions[i];
        let mut spec = paper_run(PlantParams { m: m[i][i], mgl: 0.0, k: t.k, d: t.d, b: t.b }, steps);
        spec.controller.motor = flexjoint_core::control::idapbc::MotorLaw::Paper { kp_prime: -10.0 - i as f64, kd: -5.0, kf: -5.0 };
        spec
    });
    (ChainLoop::new(chain, &transmissions, &specs).unwrap(), specs)
}

#[test]
fn the_robot_controller_gives_the_closed_loops_torques_bit_for_bit() {
    use flexjoint_core::chain::controller::{ChainController, NO_OUTPUT};
    use flexjoint_core::chain::log::JointsLog;
    use flexjoint_core::control::guard::{FaultStatus, GuardParams};
    let steps = 1500;
    let (closed_loop, specs) = three_joint_loop(steps);
    let mut log = JointsLog::new(3, steps, 1);
    assert_eq!(closed_loop.run(&mut log).divergence, None);
    let (names, columns) = (log.names(), log.into_columns());
    let column = |name: String| &columns[names.iter().position(|n| *n == name).unwrap()];
    let pairs: Vec<_> = specs.iter().map(|s| (s.controller, GuardParams::DEFAULT)).collect();
    let mut controller = ChainController::new(&pairs).unwrap();
    let mut out = [NO_OUTPUT; 3];
    for k in 0..steps {
        let x: [[f64; 4]; 3] = core::array::from_fn(|j| ["q", "dq", "th", "dth"].map(|s| column(format!("{s}[{j}]"))[k]));
        assert_eq!(controller.step(column("t".into())[k], &x, &mut out), FaultStatus::Ok);
        for (j, o) in out.iter().enumerate() {
            assert_eq!(o.out.tau_m.to_bits(), column(format!("tau_m[{j}]"))[k].to_bits(), "joint {j}, period {k}");
        }
    }
}

#[test]
fn one_joints_bad_measurement_stops_every_joint_until_reset() {
    use flexjoint_core::chain::controller::{ChainController, RobotFault, NO_OUTPUT};
    use flexjoint_core::control::guard::{FaultStatus, GuardParams};
    let (_, specs) = three_joint_loop(10);
    let pairs: Vec<_> = specs.iter().map(|s| (s.controller, GuardParams::DEFAULT)).collect();
    let mut controller = ChainController::new(&pairs).unwrap();
    let mut out = [NO_OUTPUT; 3];
    let good = [[0.1, 0.0, 0.1, 0.0]; 3];
    assert_eq!(controller.step(0.0, &good, &mut out), FaultStatus::Ok);
    assert!(out.iter().all(|o| o.out.tau_m != 0.0), "the step at q_d = 1 rad commands torque");
    let mut bad = good;
    bad[1][2] = f64::NAN;
    assert_eq!(controller.step(1e-3, &bad, &mut out), FaultStatus::BadMeasurement);
    assert_eq!(controller.fault(), Some(RobotFault { joint: 1, cause: FaultStatus::BadMeasurement }));
    // The default policy is zero torque, on every joint, and the fault holds.
    assert!(out.iter().all(|o| o.out.tau_m == 0.0 && o.status == FaultStatus::BadMeasurement));
    assert_eq!(controller.step(2e-3, &good, &mut out), FaultStatus::Latched);
    assert!(out.iter().all(|o| o.out.tau_m == 0.0 && o.status == FaultStatus::Latched));
    controller.reset();
    assert_eq!(controller.step(5.0, &good, &mut out), FaultStatus::Ok);
    assert_eq!(controller.fault(), None);
}

#[test]
fn a_chain_batchs_rows_are_its_single_runs_and_a_cancelled_batch_completes_none() {
    use flexjoint_core::batch::Control;
    use flexjoint_core::chain::batch::{run_chains, ChainRow};
    use flexjoint_core::chain::closed_loop::ChainLoop;
    let steps = 800;
    let (base, _) = three_joint_loop(steps);
    // Runs that differ in their initial state; the last one leaves its bounds.
    let mut runs: Vec<ChainLoop> = (0..5).map(|r| {
        let mut run = base;
        run.x0[0] = Wide::<8>(core::array::from_fn(|j| if j < 3 { 0.01 * r as f64 * (j as f64 - 1.0) } else { 0.0 }));
        run
    }).collect();
    runs[4].model.max_abs = Wide([1e-3; 8]);
    let mut rows = vec![ChainRow::default(); runs.len()];
    let control = Control::default();
    run_chains(&runs[..], &mut rows, &control);
    assert_eq!(control.done.load(core::sync::atomic::Ordering::Relaxed), runs.len());
    for (run, row) in runs.iter().zip(&rows) {
        let mut metrics = flexjoint_core::Metrics::lanes(run.window_start, run.model.ts);
        let outcome = run.run(&mut metrics);
        assert!(row.completed);
        assert_eq!((row.steps, row.divergence), (outcome.steps, outcome.divergence));
        for joint in 0..3 {
            assert_eq!(row.metrics[joint].values().map(f64::to_bits), metrics.lane(joint).summary().values().map(f64::to_bits));
        }
    }
    assert!(rows[4].divergence.is_some() && rows[4].steps < steps);
    #[cfg(feature = "parallel")]
    {
        // On a pool of its own (with the stack of chain::batch::POOL_STACK), the same rows.
        let bits = |row: &ChainRow| (row.steps, row.divergence, row.completed, row.metrics.map(|m| m.values().map(f64::to_bits)));
        let mut pooled = vec![ChainRow::default(); runs.len()];
        flexjoint_core::chain::batch::run_chains_threads(&runs[..], &mut pooled, &Control::default(), 2).expect("a pool of two threads");
        assert_eq!(pooled.iter().map(bits).collect::<Vec<_>>(), rows.iter().map(bits).collect::<Vec<_>>());
    }
    let cancelled = Control::default();
    cancelled.cancel.store(true, core::sync::atomic::Ordering::Relaxed);
    let mut rows = vec![ChainRow::default(); runs.len()];
    run_chains(&runs[..], &mut rows, &cancelled);
    assert!(rows.iter().all(|r| !r.completed));
}
