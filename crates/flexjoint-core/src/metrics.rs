//! Online metrics of a run, accumulated at the control rate whatever the log decimation
//! (T-eqs. 20-26). e = q - q_d (eq. 11). "Window" is t in [window_start, T]: the steady part
//! after the q_d step's transient (default 2 s, the paper's Section IV reading).

use crate::math::sqrt;
use crate::sim::{Recorder, Sample};

/// Accumulator; [`Metrics::summary`] gives the numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    window_start: f64,
    ts: f64,
    n_window: u64,
    sum_e2: f64,
    max_e: f64,
    iae: f64,
    peak_tau_m: f64,
    sum_track2: f64,
    max_sigma: f64,
    tv_tau_m: f64,
    tv_th_d: f64,
    previous: Option<(f64, f64)>,
}

/// The metrics of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MetricsSummary {
    /// RMS of e over the window [rad].
    pub rms_e: f64,
    /// max |e| over the window [rad].
    pub max_e: f64,
    /// Integral of |e| over the whole run [rad s].
    pub iae: f64,
    /// max |tau_m| over the whole run [N m].
    pub peak_tau_m: f64,
    /// Total variation of tau_m over the window, per second [N m/s].
    pub tv_tau_m: f64,
    /// RMS of th - th_d over the window [rad].
    pub rms_track: f64,
    /// max |sigma| over the window.
    pub max_sigma: f64,
    /// Total variation of th_d over the window, per second [rad/s].
    pub tv_th_d: f64,
    /// Duration of the window actually covered [s].
    pub window: f64,
}

impl Metrics {
    pub fn new(window_start: f64, ts: f64) -> Self {
        Metrics {
            window_start,
            ts,
            n_window: 0,
            sum_e2: 0.0,
            max_e: 0.0,
            iae: 0.0,
            peak_tau_m: 0.0,
            sum_track2: 0.0,
            max_sigma: 0.0,
            tv_tau_m: 0.0,
            tv_th_d: 0.0,
            previous: None,
        }
    }

    pub fn summary(&self) -> MetricsSummary {
        let n = self.n_window as f64;
        let window = n * self.ts;
        let per_s = |x: f64| if window > 0.0 { x / window } else { f64::NAN };
        let rms = |s: f64| if n > 0.0 { sqrt(s / n) } else { f64::NAN };
        MetricsSummary {
            rms_e: rms(self.sum_e2),
            max_e: if n > 0.0 { self.max_e } else { f64::NAN },
            iae: self.iae,
            peak_tau_m: self.peak_tau_m,
            tv_tau_m: per_s(self.tv_tau_m),
            rms_track: rms(self.sum_track2),
            max_sigma: if n > 0.0 { self.max_sigma } else { f64::NAN },
            tv_th_d: per_s(self.tv_th_d),
            window,
        }
    }
}

impl Recorder for Metrics {
    #[inline(always)]
    fn record(&mut self, s: &Sample) {
        let e = s.x[0] - s.out.q_d;
        self.iae += e.abs() * self.ts;
        self.peak_tau_m = self.peak_tau_m.max(s.out.tau_m.abs());
        // Half a period of slack: t = k Ts is not exact in floating point.
        if s.t + 0.5 * self.ts < self.window_start {
            return;
        }
        self.n_window += 1;
        self.sum_e2 += e * e;
        self.max_e = self.max_e.max(e.abs());
        let track = s.x[2] - s.out.th_d;
        self.sum_track2 += track * track;
        self.max_sigma = self.max_sigma.max(s.out.sigma.abs());
        if let Some((tau_m, th_d)) = self.previous {
            self.tv_tau_m += (s.out.tau_m - tau_m).abs();
            self.tv_th_d += (s.out.th_d - th_d).abs();
        }
        self.previous = Some((s.out.tau_m, s.out.th_d));
    }
}
