//! Benchmarks of flexjoint.
//!
//! [`flat_loop`] is the yardstick: the paper's proposed controller (DOB of order 2 + IDA-PBC
//! eq. 27 + ISMC) closed around plant eq. 1 with both disturbances, written as one plain
//! function — no blocks, traits, options or logging — with the same floating-point operations in
//! the same order as the engine (`flexjoint_core::run` with a `Metrics` recorder). A test checks
//! that both give bit-identical states and metrics, so the yardstick measures the same work.

use flexjoint_core::control::MotorLaw;
// The engine's sine (crates/flexjoint-core/src/lane/sine.rs): the yardstick computes what the
// engine computes, and a batch lane what a single run does.
use flexjoint_core::math::sin;
use flexjoint_core::{Controller, ControllerConfig, Disturbances, PlantParams, SimConfig};

/// The paper's closed loop with both disturbances: plant and model of Table 2, q_d = 1 rad
/// step, tau_f = 100 sin 5t, tau_ext = 10 sin 5t, the gains of `scenarios/paper/proposed_both.toml`.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    pub plant: PlantParams,
    pub controller: ControllerConfig,
    pub sim: SimConfig,
    pub disturbances: Disturbances,
    pub window_start: f64,
}

impl Setup {
    /// The proposed controller, both disturbances, control period `ts` for `steps` periods.
    pub fn proposed_both(ts: f64, steps: usize) -> Setup {
        Setup {
            plant: PlantParams::PAPER,
            controller: ControllerConfig::paper_proposed(ts),
            sim: SimConfig { ts, substeps: 1, steps, x0: [0.0; 4], max_abs: 1e6 },
            disturbances: Disturbances::paper_both(),
            window_start: 2.0,
        }
    }

    /// The numbers the flat loop needs, the DOB filters designed by the core (design time).
    pub fn flat(&self) -> FlatParams {
        let controller = Controller::new(&self.controller).expect("valid setup");
        let (q, qg) = controller.dob().expect("DOB on").filters();
        assert!(q.n == 2 && qg.n == 3, "the flat loop is written for a DOB of order 2");
        let MotorLaw::Paper { kp_prime, kd, kf } = self.controller.motor else { panic!("law paper") };
        let ismc = self.controller.ismc.expect("ISMC on");
        let [f, e] = [self.disturbances.tau_f.terms()[0], self.disturbances.tau_ext.terms()[0]];
        assert!(f.omega == e.omega && f.phase == 0.0 && e.phase == 0.0 && f.t0 == 0.0 && e.t0 == 0.0, "one sine argument");
        let q_rest = q.rest(1.0).x;
        let qg_rest = qg.rest(1.0).x;
        FlatParams {
            inv_m: 1.0 / self.plant.m,
            mgl: self.plant.mgl,
            k: self.plant.k,
            d: self.plant.d,
            inv_b: 1.0 / self.plant.b,
            model_k: self.controller.model.k,
            model_d: self.controller.model.d,
            ratio: self.controller.model.b / self.controller.b0,
            b0: self.controller.b0,
            q_d: self.controller.reference.terms()[0].amplitude,
            link_kp: self.controller.link.kp,
            link_kd: self.controller.link.kd,
            qa: [[q.a[0][0], q.a[0][1]], [q.a[1][0], q.a[1][1]]],
            qb: [q.b[0], q.b[1]],
            qc: [q.c[0], q.c[1]],
            qd: q.d,
            q_rest: [q_rest[0], q_rest[1]],
            ga: core::array::from_fn(|i| core::array::from_fn(|j| qg.a[i][j])),
            gb: [qg.b[0], qg.b[1], qg.b[2]],
            gc: [qg.c[0], qg.c[1], qg.c[2]],
            gd: qg.d,
            g_rest: [qg_rest[0], qg_rest[1], qg_rest[2]],
            kp_prime,
            kd,
            kf,
            d_max: ismc.d_max,
            ts: self.sim.ts,
            steps: self.sim.steps,
            max_abs: self.sim.max_abs,
            window_start: self.window_start,
            f_amp: f.amplitude,
            e_amp: e.amplitude,
            omega: f.omega,
        }
    }
}

/// Plain numbers for [`flat_loop`].
#[derive(Debug, Clone, Copy)]
pub struct FlatParams {
    /// 1/M and 1/B, computed once as a careful loop (and the engine) does.
    pub inv_m: f64,
    pub mgl: f64,
    pub k: f64,
    pub d: f64,
    pub inv_b: f64,
    pub model_k: f64,
    pub model_d: f64,
    pub ratio: f64,
    pub b0: f64,
    pub q_d: f64,
    pub link_kp: f64,
    pub link_kd: f64,
    pub qa: [[f64; 2]; 2],
    pub qb: [f64; 2],
    pub qc: [f64; 2],
    pub qd: f64,
    pub q_rest: [f64; 2],
    pub ga: [[f64; 3]; 3],
    pub gb: [f64; 3],
    pub gc: [f64; 3],
    pub gd: f64,
    pub g_rest: [f64; 3],
    pub kp_prime: f64,
    pub kd: f64,
    pub kf: f64,
    pub d_max: f64,
    pub ts: f64,
    pub steps: usize,
    pub max_abs: f64,
    pub window_start: f64,
    pub f_amp: f64,
    pub e_amp: f64,
    /// The sine argument's frequency, the same for both disturbances.
    pub omega: f64,
}

/// What the flat loop returns: final state, periods run and the metrics of `Metrics::summary`
/// that the engine reports (rms_e, max_e, iae, peak_tau_m, rms_track, max_sigma, tv_tau_m,
/// tv_th_d).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatOut {
    pub x: [f64; 4],
    pub steps: usize,
    pub metrics: [f64; 8],
}

/// The closed loop in one function. Equations: link law T-eq. 6; DOB eqs. 8-10 (T-eq. 9) with
/// ZOH filters (T-eq. 10); IDA-PBC eq. 27; ISMC eqs. 29-34 (T-eq. 17); inertia reduction eq. 2;
/// plant eq. 1 by RK4; metrics T-eqs. 20-26.
pub fn flat_loop(p: &FlatParams) -> FlatOut {
    flat_loop_logged(p, |_| {})
}

/// [`flat_loop`] writing every period's row into `rows` (row-major, 13 values per period; rows
/// beyond its length are dropped), as a hand-written loop would keep its trajectory.
#[inline(never)]
pub fn flat_loop_into(p: &FlatParams, rows: &mut [f64]) -> FlatOut {
    let mut slots = rows.chunks_exact_mut(13);
    flat_loop_logged(p, |row| {
        if let Some(slot) = slots.next() {
            slot.copy_from_slice(row);
        }
    })
}

/// [`flat_loop`] handing every period's row (t, x, then the controller signals, in the order of
/// `TrajectoryLog::NAMES`) to `log`: the cost of keeping a trajectory, written by hand.
#[inline(always)]
pub fn flat_loop_logged(p: &FlatParams, mut log: impl FnMut(&[f64; 13])) -> FlatOut {
    let (ts, h) = (p.ts, p.ts / 1.0);
    let mut x = [0.0f64; 4];
    let (mut qx, mut gx) = ([0.0f64; 2], [0.0f64; 3]);
    let mut z4 = 0.0;
    let (mut n_w, mut sum_e2, mut max_e, mut iae, mut peak, mut sum_tr2, mut max_s, mut tv_u, mut tv_th) =
        (0u64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut prev: Option<(f64, f64)> = None;
    let deriv = |x: &[f64; 4], tau_m: f64, tt: f64| -> [f64; 4] {
        // Both disturbances have the same sine argument: one sine, two amplitudes.
        let s = sin(p.omega * (tt - 0.0) + 0.0);
        let (tau_f, tau_ext) = (p.f_amp * s, p.e_amp * s);
        let tau = p.k * (x[2] - x[0]) + p.d * (x[3] - x[1]);
        [x[1], (tau + tau_ext - p.mgl * sin(x[0])) * p.inv_m, x[3], (tau_m + tau_f - tau) * p.inv_b]
    };
    let mut steps = p.steps;
    for k in 0..p.steps {
        let t = k as f64 * ts;
        let [q, dq, th, dth] = x;
        // Controller.
        let q_d = if t >= 0.0 { p.q_d } else { 0.0 };
        let tau = p.model_k * (th - q) + p.model_d * (dth - dq);
        let th_c = q_d + p.link_kp * (q_d - q) + p.link_kd * (0.0 - dq);
        if k == 0 {
            for i in 0..2 {
                qx[i] = p.q_rest[i] * q;
            }
            for i in 0..3 {
                gx[i] = p.g_rest[i] * q;
            }
            z4 = dth;
        }
        let mut yg = p.gd * q;
        for i in 0..3 {
            yg += p.gc[i] * gx[i];
        }
        let mut yq = p.qd * 0.0;
        for i in 0..2 {
            yq += p.qc[i] * qx[i];
        }
        let dhat = yg - yq;
        let th_d = th_c - dhat;
        let mut ng = [0.0; 3];
        for i in 0..3 {
            let mut acc = p.gb[i] * q;
            for j in 0..3 {
                acc += p.ga[i][j] * gx[j];
            }
            ng[i] = acc;
        }
        gx = ng;
        let mut nq = [0.0; 2];
        for i in 0..2 {
            let mut acc = p.qb[i] * th_d;
            for j in 0..2 {
                acc += p.qa[i][j] * qx[j];
            }
            nq[i] = acc;
        }
        qx = nq;
        let u0 = p.kd * dth + p.kp_prime * (th - th_d) + p.kf * (th - q);
        let sigma = (dth - z4) / p.b0;
        let sw = if sigma > 0.0 { 1.0 } else if sigma < 0.0 { -1.0 } else { 0.0 };
        z4 += ts * (u0 - tau) / p.b0;
        let u_d = -p.d_max * sw;
        let tau_m = p.ratio * (u0 + u_d) + (1.0 - p.ratio) * tau;
        if !(tau_m.abs() <= p.max_abs) {
            steps = k;
            break;
        }
        // Metrics.
        let e = q - q_d;
        iae += e.abs() * ts;
        peak = peak.max(tau_m.abs());
        if t + 0.5 * ts >= p.window_start {
            n_w += 1;
            sum_e2 += e * e;
            max_e = max_e.max(e.abs());
            let track = th - th_d;
            sum_tr2 += track * track;
            max_s = max_s.max(sigma.abs());
            if let Some((u_prev, th_prev)) = prev {
                tv_u += (tau_m - u_prev).abs();
                tv_th += (th_d - th_prev).abs();
            }
            prev = Some((tau_m, th_d));
        }
        log(&[t, q, dq, th, dth, q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat]);
        // Plant: one RK4 step.
        let k1 = deriv(&x, tau_m, t);
        let mut x2 = x;
        for i in 0..4 {
            x2[i] += 0.5 * h * k1[i];
        }
        let k2 = deriv(&x2, tau_m, t + 0.5 * h);
        let mut x3 = x;
        for i in 0..4 {
            x3[i] += 0.5 * h * k2[i];
        }
        let k3 = deriv(&x3, tau_m, t + 0.5 * h);
        let mut x4 = x;
        for i in 0..4 {
            x4[i] += h * k3[i];
        }
        let k4 = deriv(&x4, tau_m, t + h);
        for i in 0..4 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if !(x[0].abs() <= p.max_abs && x[1].abs() <= p.max_abs && x[2].abs() <= p.max_abs && x[3].abs() <= p.max_abs) {
            steps = k + 1;
            break;
        }
    }
    let n = n_w as f64;
    let window = n * ts;
    FlatOut {
        x,
        steps,
        metrics: [
            (sum_e2 / n).sqrt(),
            max_e,
            iae,
            peak,
            (sum_tr2 / n).sqrt(),
            max_s,
            tv_u / window,
            tv_th / window,
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexjoint_core::{run, Metrics};

    #[test]
    fn flat_loop_rows_are_the_engine_log_bit_for_bit() {
        let ts = 1e-4;
        let setup = Setup::proposed_both(ts, 5000);
        let mut rows = vec![0.0; 13 * setup.sim.steps];
        flat_loop_into(&setup.flat(), &mut rows);
        let mut controller = Controller::new(&setup.controller).unwrap();
        let mut log = flexjoint_core::sim::TrajectoryLog::new(setup.sim.steps, 1);
        run(&setup.plant, &mut controller, &setup.sim, &setup.disturbances, &mut log);
        assert_eq!(log.len(), setup.sim.steps);
        for (c, name) in flexjoint_core::sim::TrajectoryLog::NAMES.iter().enumerate() {
            let flat: Vec<u64> = rows.iter().skip(c).step_by(13).map(|v| v.to_bits()).collect();
            let engine: Vec<u64> = log.column(c).iter().map(|v| v.to_bits()).collect();
            assert!(flat == engine, "column {name}");
        }
    }

    #[test]
    fn flat_loop_is_the_engine_bit_for_bit() {
        for ts in [1e-4, 1e-3] {
            let setup = Setup::proposed_both(ts, (3.0 / ts) as usize);
            let flat = flat_loop(&setup.flat());
            let mut controller = Controller::new(&setup.controller).unwrap();
            let mut metrics = Metrics::new(setup.window_start, ts);
            let outcome = run(&setup.plant, &mut controller, &setup.sim, &setup.disturbances, &mut metrics);
            assert_eq!(outcome.steps, flat.steps);
            let m = metrics.summary();
            let engine = [m.rms_e, m.max_e, m.iae, m.peak_tau_m, m.rms_track, m.max_sigma, m.tv_tau_m, m.tv_th_d];
            for (a, b) in engine.iter().zip(flat.metrics) {
                assert_eq!(a.to_bits(), b.to_bits(), "{engine:?} vs {:?}", flat.metrics);
            }
        }
    }
}
