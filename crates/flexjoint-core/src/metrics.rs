//! Online metrics of a run, accumulated at the control rate whatever the log decimation
//! (T-eqs. 20-26). e = q - q_d (eq. 11). "Window" is t in [window_start, T]: the steady part
//! after the q_d step's transient (default 2 s, the paper's Section IV reading). Written over
//! a [`Lane`]: the accumulators of one run, or of runs side by side (each lane records only
//! while it is live).

use crate::lane::Lane;
use crate::math::sqrt;
use crate::sim::{Recorder, Sample};

/// Accumulator; [`Metrics::summary`] gives the numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics<L: Lane = f64> {
    window_start: L,
    ts: f64,
    /// Periods in the window (a count, exact in floating point up to 2^53).
    n_window: L,
    sum_e2: L,
    max_e: L,
    iae: L,
    peak_tau_m: L,
    sum_track2: L,
    max_sigma: L,
    tv_tau_m: L,
    tv_th_d: L,
    /// tau_m and th_d of the previous period in the window, where `has_previous`.
    previous: (L, L),
    has_previous: L::Mask,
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

/// Names of the metrics, in the order of [`MetricsSummary::values`].
pub const METRIC_NAMES: [&str; 9] = ["rms_e", "max_e", "iae", "peak_tau_m", "tv_tau_m", "rms_track", "max_sigma", "tv_th_d", "window"];

impl MetricsSummary {
    /// The metrics in the order of [`METRIC_NAMES`]. The destructuring names every field, so a
    /// metric added to the struct does not build until it is named here too.
    pub fn values(&self) -> [f64; 9] {
        let MetricsSummary { rms_e, max_e, iae, peak_tau_m, tv_tau_m, rms_track, max_sigma, tv_th_d, window } = *self;
        [rms_e, max_e, iae, peak_tau_m, tv_tau_m, rms_track, max_sigma, tv_th_d, window]
    }
}

impl Metrics {
    pub fn new(window_start: f64, ts: f64) -> Self {
        Metrics::lanes(window_start, ts)
    }

    pub fn summary(&self) -> MetricsSummary {
        let n = self.n_window;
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

impl<L: Lane> Metrics<L> {
    /// Empty accumulators for runs whose windows start at `window_start`, at control period `ts`.
    pub fn lanes(window_start: L, ts: f64) -> Self {
        let zero = L::splat(0.0);
        Metrics {
            window_start,
            ts,
            n_window: zero,
            sum_e2: zero,
            max_e: zero,
            iae: zero,
            peak_tau_m: zero,
            sum_track2: zero,
            max_sigma: zero,
            tv_tau_m: zero,
            tv_th_d: zero,
            previous: (zero, zero),
            has_previous: L::mask_splat(false),
        }
    }

    /// The accumulators of lane `i`.
    pub fn lane(&self, i: usize) -> Metrics {
        Metrics {
            window_start: self.window_start.lane(i),
            ts: self.ts,
            n_window: self.n_window.lane(i),
            sum_e2: self.sum_e2.lane(i),
            max_e: self.max_e.lane(i),
            iae: self.iae.lane(i),
            peak_tau_m: self.peak_tau_m.lane(i),
            sum_track2: self.sum_track2.lane(i),
            max_sigma: self.max_sigma.lane(i),
            tv_tau_m: self.tv_tau_m.lane(i),
            tv_th_d: self.tv_th_d.lane(i),
            previous: (self.previous.0.lane(i), self.previous.1.lane(i)),
            has_previous: L::mask_lane(self.has_previous, i),
        }
    }
}

impl<L: Lane> Recorder<L> for Metrics<L> {
    #[inline(always)]
    fn record(&mut self, s: &Sample<L>) {
        let live = s.live;
        let e = s.x[0] - s.out.q_d;
        self.iae = L::select(live, self.iae + e.abs() * L::splat(self.ts), self.iae);
        self.peak_tau_m = L::select(live, self.peak_tau_m.max(s.out.tau_m.abs()), self.peak_tau_m);
        // Half a period of slack: t = k Ts is not exact in floating point.
        let window = live & !L::splat(s.t + 0.5 * self.ts).lt(self.window_start);
        if !L::any(window) {
            return;
        }
        self.n_window = L::select(window, self.n_window + L::splat(1.0), self.n_window);
        self.sum_e2 = L::select(window, self.sum_e2 + e * e, self.sum_e2);
        self.max_e = L::select(window, self.max_e.max(e.abs()), self.max_e);
        let track = s.x[2] - s.out.th_d;
        self.sum_track2 = L::select(window, self.sum_track2 + track * track, self.sum_track2);
        self.max_sigma = L::select(window, self.max_sigma.max(s.out.sigma.abs()), self.max_sigma);
        let changes = window & self.has_previous;
        self.tv_tau_m = L::select(changes, self.tv_tau_m + (s.out.tau_m - self.previous.0).abs(), self.tv_tau_m);
        self.tv_th_d = L::select(changes, self.tv_th_d + (s.out.th_d - self.previous.1).abs(), self.tv_th_d);
        self.previous = (L::select(window, s.out.tau_m, self.previous.0), L::select(window, s.out.th_d, self.previous.1));
        self.has_previous = self.has_previous | window;
    }
}
