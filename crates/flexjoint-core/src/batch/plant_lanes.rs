//! The plant half of a period for the live runs of a lock-step group, laid out component by
//! component (run a is column a of every array), so that the arithmetic of the runs proceeds
//! side by side in vector registers and only the sines go one run at a time.
//!
//! Each run performs exactly the operations of `PlantRates::derivative` inside
//! `integrate::rk4_step_inputs`, in the same order, with motor friction joining tau_f as in
//! `sim::run_with`: the results are bit for bit those of a single run.

use super::LANES;
use crate::friction::{Friction, MotorFriction};
use crate::math::sin;
use crate::plant::{PlantParams, State};

/// One value per lane.
type Lanes = [f64; LANES];

/// The state, or its rate, of every lane: component i of lane a is `[i][a]`.
type StateLanes = [Lanes; 4];

/// Plant parameters, held torque and state of up to [`LANES`] runs. Lanes past `n` hold a
/// harmless plant at rest (unit inertias, no spring), so that whole-width arithmetic on them
/// stays finite and costs no more than on live lanes.
pub(super) struct PlantLanes {
    n: usize,
    /// 1/M, as `PlantRates`.
    inv_m: Lanes,
    mgl: Lanes,
    k: Lanes,
    d: Lanes,
    /// 1/B.
    inv_b: Lanes,
    friction: [Option<Friction>; LANES],
    any_friction: bool,
    /// Motor torque held over the period.
    pub tau_m: Lanes,
    /// State at the start of the substep.
    pub x: StateLanes,
}

impl PlantLanes {
    /// The lanes of `plants` (at most [`LANES`]), in order.
    pub fn new(plants: &[(PlantParams, Option<Friction>)]) -> Self {
        assert!(plants.len() <= LANES, "at most LANES runs per group");
        let mut lanes = PlantLanes {
            n: plants.len(),
            inv_m: [1.0; LANES],
            mgl: [0.0; LANES],
            k: [0.0; LANES],
            d: [0.0; LANES],
            inv_b: [1.0; LANES],
            friction: [None; LANES],
            any_friction: false,
            tau_m: [0.0; LANES],
            x: [[0.0; LANES]; 4],
        };
        for (a, (plant, friction)) in plants.iter().enumerate() {
            let rates = plant.rates();
            [lanes.inv_m[a], lanes.mgl[a], lanes.k[a], lanes.d[a], lanes.inv_b[a]] = [rates.inv_m, plant.mgl, plant.k, plant.d, rates.inv_b];
            lanes.friction[a] = *friction;
            lanes.any_friction |= friction.is_some();
        }
        lanes
    }

    /// Lane `a`'s state.
    pub fn state(&self, a: usize) -> State {
        [self.x[0][a], self.x[1][a], self.x[2][a], self.x[3][a]]
    }

    pub fn set_state(&mut self, a: usize, x: &State) {
        for (component, value) in self.x.iter_mut().zip(x) {
            component[a] = *value;
        }
    }

    /// One RK4 step of length `h` of every lane (`integrate::rk4_step_inputs`), with tau_f and
    /// tau_ext of each lane at the three distinct stage times (index: stage time, then lane).
    #[inline(always)]
    pub fn rk4_step(&mut self, h: f64, tau_f: &[Lanes; 3], tau_ext: &[Lanes; 3]) {
        let x = self.x;
        let k1 = self.rates(&x, &tau_f[0], &tau_ext[0]);
        let k2 = self.rates(&axpy(&x, 0.5 * h, &k1), &tau_f[1], &tau_ext[1]);
        let k3 = self.rates(&axpy(&x, 0.5 * h, &k2), &tau_f[1], &tau_ext[1]);
        let k4 = self.rates(&axpy(&x, h, &k3), &tau_f[2], &tau_ext[2]);
        for i in 0..4 {
            for a in 0..LANES {
                self.x[i][a] += h / 6.0 * (k1[i][a] + 2.0 * k2[i][a] + 2.0 * k3[i][a] + k4[i][a]);
            }
        }
    }

    /// `PlantRates::derivative` of every lane at state `x`.
    #[inline(always)]
    fn rates(&self, x: &StateLanes, tau_f: &Lanes, tau_ext: &Lanes) -> StateLanes {
        // The sines one lane at a time; then everything else across the lanes.
        let mut sin_q = [0.0; LANES];
        for (s, &q) in sin_q[..self.n].iter_mut().zip(&x[0]) {
            *s = sin(q);
        }
        let mut tau_f = *tau_f;
        if self.any_friction {
            for a in 0..self.n {
                if let Some(friction) = &self.friction[a] {
                    tau_f[a] = friction.added_to(tau_f[a], x[3][a]);
                }
            }
        }
        let mut out = [[0.0; LANES]; 4];
        for a in 0..LANES {
            let tau = self.k[a] * (x[2][a] - x[0][a]) + self.d[a] * (x[3][a] - x[1][a]);
            out[0][a] = x[1][a];
            out[1][a] = (tau + tau_ext[a] - self.mgl[a] * sin_q[a]) * self.inv_m[a];
            out[2][a] = x[3][a];
            out[3][a] = (self.tau_m[a] + tau_f[a] - tau) * self.inv_b[a];
        }
        out
    }
}

/// `x + c y` for every lane, as `integrate::rk4_step_inputs`'s axpy.
#[inline(always)]
fn axpy(x: &StateLanes, c: f64, y: &StateLanes) -> StateLanes {
    let mut out = *x;
    for i in 0..4 {
        for a in 0..LANES {
            out[i][a] += c * y[i][a];
        }
    }
    out
}
