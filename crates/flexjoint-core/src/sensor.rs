//! What the controller measures: the plant state through an encoder, noise and a delay
//! (T-eqs. 40-42). The ideal sensor is the identity and costs nothing.

use crate::error::{non_negative, ConfigError};
use crate::lane::Lane;
use crate::plant::{State, States};
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Longest measurement delay, in control periods.
pub const MAX_DELAY: usize = 64;

/// Turns the true state into the controller's measurement, once per control period (of one
/// run, or of runs side by side).
pub trait Sense<L: Lane = f64> {
    fn measure(&mut self, x: &States<L>) -> States<L>;
}

/// Perfect, instantaneous measurement of x = (q, q', th, th').
#[derive(Debug, Clone, Copy, Default)]
pub struct Ideal;

impl<L: Lane> Sense<L> for Ideal {
    #[inline(always)]
    fn measure(&mut self, x: &States<L>) -> States<L> {
        *x
    }
}

/// A sensor that runs decide at run time: `None` is [`Ideal`]. The batch's kernels take this,
/// so that one compilation serves runs with and without a sensor model.
impl<L: Lane, S: Sense<L>> Sense<L> for Option<S> {
    #[inline(always)]
    fn measure(&mut self, x: &States<L>) -> States<L> {
        match self {
            Some(sensor) => sensor.measure(x),
            None => Ideal.measure(x),
        }
    }
}

/// Sensor imperfections; all off by default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorParams {
    /// Standard deviation of the additive Gaussian noise on (q, q', th, th') [rad, rad/s].
    pub noise_std: [f64; 4],
    /// Encoder counts per revolution on q and th (0: no quantisation).
    pub counts_per_rev: u32,
    /// Delay of the whole measurement in control periods (0 ..= 64).
    pub delay: usize,
    /// Seed of the noise generator (xoshiro256++): the same seed, the same noise.
    pub seed: u64,
}

impl SensorParams {
    pub const IDEAL: SensorParams = SensorParams { noise_std: [0.0; 4], counts_per_rev: 0, delay: 0, seed: 0 };
}

/// A realistic sensor: delay line, encoder quantisation of the angles, Gaussian noise.
#[derive(Debug, Clone)]
pub struct Sensor {
    params: SensorParams,
    resolution: f64,
    rng: Xoshiro256PlusPlus,
    history: [State; MAX_DELAY + 1],
    written: usize,
}

const NOISE_FIELDS: [&str; 4] = ["sensor.noise_q", "sensor.noise_dq", "sensor.noise_th", "sensor.noise_dth"];

impl Sensor {
    pub fn new(params: SensorParams) -> Result<Self, ConfigError> {
        for (field, std) in NOISE_FIELDS.iter().zip(params.noise_std) {
            non_negative(field, std)?;
        }
        if params.delay > MAX_DELAY {
            return Err(ConfigError { field: "sensor.delay", value: params.delay as f64, allowed: "integers 0 ..= 64" });
        }
        let resolution = if params.counts_per_rev == 0 { 0.0 } else { 2.0 * core::f64::consts::PI / params.counts_per_rev as f64 };
        Ok(Sensor {
            params,
            resolution,
            rng: Xoshiro256PlusPlus::seed_from_u64(params.seed),
            history: [[0.0; 4]; MAX_DELAY + 1],
            written: 0,
        })
    }

    /// Back to the start: empty delay line, noise sequence from the seed again.
    pub fn reset(&mut self) {
        *self = Sensor::new(self.params).expect("parameters were checked at construction");
    }

    /// The state `delay` periods ago (the oldest one while the line fills: the sensor held its
    /// first reading), quantised to the encoder resolution (T-eq. 41), plus noise (T-eq. 42).
    // Inlined wherever it is called: out of line, the loop around it came out compiled
    // differently and slower (docs/performance.md, "Measured design decisions").
    #[inline(always)]
    fn sample(&mut self, x: &State) -> State {
        let slot = self.written % (MAX_DELAY + 1);
        self.history[slot] = *x;
        let back = self.params.delay.min(self.written);
        let mut y = self.history[(self.written + MAX_DELAY + 1 - back) % (MAX_DELAY + 1)];
        self.written += 1;
        if self.resolution > 0.0 {
            for i in [0, 2] {
                y[i] = crate::math::round(y[i] / self.resolution) * self.resolution;
            }
        }
        for (value, std) in y.iter_mut().zip(self.params.noise_std) {
            if std > 0.0 {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                *value += std * z;
            }
        }
        y
    }
}

impl Sense for Sensor {
    #[inline]
    fn measure(&mut self, x: &State) -> State {
        self.sample(x)
    }
}
