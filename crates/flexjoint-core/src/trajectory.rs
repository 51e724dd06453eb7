//! The trajectory log: every `decimate`-th control period of a run kept in memory, one row of
//! 13 values per period (std only).

use core::mem::{ManuallyDrop, MaybeUninit};

use crate::sim::{Recorder, Sample};

/// How far ahead of the row being written [`TrajectoryLog::record`] asks for the cache lines
/// of every column: 64 rows, eight lines (docs/performance.md, "Measured design decisions").
const PREFETCH_ROWS_AHEAD: usize = 64;
/// f64 values in a 64-byte cache line: a column needs a new line every 8 rows.
const ROWS_PER_LINE: usize = 8;

/// Trajectory log kept in memory, every `decimate`-th period (std only). The buffer is
/// allocated up front for every period of the run, so recording never allocates; one
/// column-major buffer rather than a vector per column, so that a row costs 13 stores and one
/// bound check. The buffer is not zeroed first, since each row is written before anything reads
/// it, and zeroing it cost a run with a fresh log a sixth of its time (docs/performance.md,
/// "Measured design decisions").
#[derive(Clone)]
pub struct TrajectoryLog {
    decimate: usize,
    /// Rows reserved per column.
    capacity: usize,
    /// Rows recorded.
    len: usize,
    /// Column c, in the order of [`TrajectoryLog::NAMES`], is `data[c * capacity..][..capacity]`;
    /// its first `len` rows are written, the others not (yet).
    data: std::vec::Vec<MaybeUninit<f64>>,
}

impl TrajectoryLog {
    /// Column names: time, state, then the controller signals of
    /// [`ControlOutput`](crate::control::ControlOutput).
    pub const NAMES: [&'static str; 13] =
        ["t", "q", "dq", "th", "dth", "q_d", "th_d", "tau", "u0", "u_d", "tau_m", "sigma", "dhat"];

    /// A log with room for `steps` periods recorded every `decimate`-th.
    pub fn new(steps: usize, decimate: usize) -> Self {
        let decimate = decimate.max(1);
        let capacity = steps.div_ceil(decimate);
        // Checked, since `record` writes unchecked within 13 * capacity.
        let size = Self::NAMES.len().checked_mul(capacity).unwrap_or_else(|| log_too_large(steps));
        let mut data = std::vec::Vec::with_capacity(size);
        // SAFETY: the capacity is reserved, and a MaybeUninit needs no initialisation.
        unsafe { data.set_len(size) };
        TrajectoryLog { decimate, capacity, len: 0, data }
    }

    /// Rows recorded.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Rows reserved per column.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Column `c` (index into [`TrajectoryLog::NAMES`]), the rows recorded so far.
    pub fn column(&self, c: usize) -> &[f64] {
        let rows = &self.data[c * self.capacity..][..self.len];
        // SAFETY: `record` wrote every row below `len`, and MaybeUninit<f64> has f64's layout.
        unsafe { &*(rows as *const [MaybeUninit<f64>] as *const [f64]) }
    }

    /// Forgets the rows, keeping the buffer for the next run.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The whole buffer, column-major with [`TrajectoryLog::capacity`] rows per column (the
    /// first [`TrajectoryLog::len`] of each recorded, the others NaN), for handing it over
    /// without a copy.
    pub fn into_buffer(mut self) -> std::vec::Vec<f64> {
        for column in self.data.chunks_exact_mut(self.capacity.max(1)) {
            column[self.len..].fill(MaybeUninit::new(f64::NAN));
        }
        let mut data = ManuallyDrop::new(self.data);
        // SAFETY: every element is written now (the recorded rows, then NaN), MaybeUninit<f64>
        // has f64's layout, and pointer, length and capacity come from that one vector, which
        // `ManuallyDrop` keeps from being freed twice.
        unsafe { std::vec::Vec::from_raw_parts(data.as_mut_ptr().cast::<f64>(), data.len(), data.capacity()) }
    }

    /// Asks the cache for the line that row `row + PREFETCH_ROWS_AHEAD` of each column falls in.
    /// A run's buffer outgrows the L2 cache (10.4 MB for 10^5 periods), and the 13 columns are
    /// 13 streams of stores; fetched only when the first store to a line came, the lines were
    /// most of what the log cost (docs/performance.md, "Measured design decisions").
    #[inline(always)]
    fn prefetch_ahead(&self, row: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let mut ahead = self.data.as_ptr().wrapping_add(row + PREFETCH_ROWS_AHEAD);
            for _ in Self::NAMES {
                // SAFETY: a prefetch only hints the cache: it reads nothing into the program
                // and does not fault, whatever the address (past the buffer's end, near the
                // end of a column), and `wrapping_add` made the pointer without claiming it is
                // in bounds.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(ahead.cast()) };
                ahead = ahead.wrapping_add(self.capacity);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = row;
    }
}

impl Recorder for TrajectoryLog {
    #[inline(always)]
    fn record(&mut self, s: &Sample) {
        if self.decimate != 1 && s.k % self.decimate != 0 {
            return;
        }
        let row = self.len;
        if row >= self.capacity {
            log_full(self.capacity);
        }
        if row % ROWS_PER_LINE == 0 {
            self.prefetch_ahead(row);
        }
        let o = s.out;
        let values = [s.t, s.x[0], s.x[1], s.x[2], s.x[3], o.q_d, o.th_d, o.tau, o.u0, o.u_d, o.tau_m, o.sigma, o.dhat];
        // Column c's row at c * capacity + row; indexed directly, since splitting the buffer
        // into columns (`chunks_exact_mut`) cost an integer division per row, and unchecked,
        // since a bound check per value cost more than the store (docs/performance.md).
        debug_assert_eq!(self.data.len(), Self::NAMES.len() * self.capacity);
        let mut at = row;
        for value in values {
            // SAFETY: row < capacity (checked above) and data.len() == 13 * capacity (`new`),
            // so at = c * capacity + row < 13 * capacity for every column c < 13.
            unsafe { *self.data.get_unchecked_mut(at) = MaybeUninit::new(value) };
            at += self.capacity;
        }
        self.len += 1;
    }
}

/// The log's shape and the number of rows, not the values (10^6 of them for a long run).
impl core::fmt::Debug for TrajectoryLog {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("TrajectoryLog")
            .field("decimate", &self.decimate)
            .field("capacity", &self.capacity)
            .field("len", &self.len)
            .finish()
    }
}

/// Equal logs have the same shape and the same recorded rows (the rows not yet written do not count).
impl PartialEq for TrajectoryLog {
    fn eq(&self, other: &Self) -> bool {
        (self.decimate, self.capacity, self.len) == (other.decimate, other.capacity, other.len)
            && (0..Self::NAMES.len()).all(|c| self.column(c) == other.column(c))
    }
}

/// A log whose buffer would not even be addressable.
#[cold]
#[inline(never)]
fn log_too_large(steps: usize) -> ! {
    panic!("TrajectoryLog::new: {steps} periods of 13 values do not fit in memory; log every n-th period (decimate) or fewer periods")
}

/// More rows than the log was made for: the caller reserved fewer periods than it ran.
#[cold]
#[inline(never)]
fn log_full(capacity: usize) -> ! {
    panic!("TrajectoryLog is full ({capacity} rows): make it with TrajectoryLog::new(steps, decimate) for the run's steps")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControlOutput;

    /// Period k's row holds k * 13 + c in column c.
    fn value(k: usize, c: usize) -> f64 {
        (k * 13 + c) as f64
    }

    fn record_period(log: &mut TrajectoryLog, k: usize) {
        let x = [value(k, 1), value(k, 2), value(k, 3), value(k, 4)];
        let v = |c| value(k, c);
        let out = ControlOutput { q_d: v(5), th_d: v(6), tau: v(7), u0: v(8), u_d: v(9), tau_m: v(10), sigma: v(11), dhat: v(12) };
        log.record(&Sample { k, t: value(k, 0), x: &x, out: &out, live: true });
    }

    #[test]
    fn every_kept_period_lands_in_its_row_of_every_column() {
        // Lengths around the cache-line and prefetch boundaries of `record`, whole and decimated.
        for steps in [1, 7, 8, 9, 63, 64, 65, 200] {
            for decimate in [1, 3] {
                let mut log = TrajectoryLog::new(steps, decimate);
                for k in 0..steps {
                    record_period(&mut log, k);
                }
                let kept: std::vec::Vec<usize> = (0..steps).step_by(decimate).collect();
                assert_eq!(log.len(), kept.len(), "steps {steps}, decimate {decimate}");
                for c in 0..TrajectoryLog::NAMES.len() {
                    let expected: std::vec::Vec<f64> = kept.iter().map(|&k| value(k, c)).collect();
                    assert_eq!(log.column(c), expected.as_slice(), "column {}, steps {steps}, decimate {decimate}", TrajectoryLog::NAMES[c]);
                }
            }
        }
    }

    #[test]
    fn the_handed_over_buffer_is_the_recorded_rows_then_nan() {
        let mut log = TrajectoryLog::new(10, 1);
        for k in 0..4 {
            record_period(&mut log, k);
        }
        let buffer = log.into_buffer();
        assert_eq!(buffer.len(), 13 * 10);
        for (c, column) in buffer.chunks_exact(10).enumerate() {
            let recorded: std::vec::Vec<f64> = (0..4).map(|k| value(k, c)).collect();
            assert_eq!(&column[..4], recorded.as_slice(), "column {}", TrajectoryLog::NAMES[c]);
            assert!(column[4..].iter().all(|v| v.is_nan()), "column {}: {:?}", TrajectoryLog::NAMES[c], &column[4..]);
        }
    }

    #[test]
    fn a_cleared_log_records_its_next_run_from_the_first_row() {
        let mut log = TrajectoryLog::new(5, 1);
        for k in 0..5 {
            record_period(&mut log, k);
        }
        log.clear();
        assert!(log.is_empty());
        for k in 10..12 {
            record_period(&mut log, k);
        }
        assert_eq!(log.column(0), &[value(10, 0), value(11, 0)]);
        assert_eq!(log.column(12), &[value(10, 12), value(11, 12)]);
    }

    #[test]
    #[should_panic(expected = "do not fit in memory")]
    fn a_log_beyond_the_address_space_is_refused_before_allocating() {
        TrajectoryLog::new(usize::MAX / 4, 1);
    }

    #[test]
    #[should_panic(expected = "TrajectoryLog is full")]
    fn a_period_beyond_the_reserved_rows_is_refused() {
        let mut log = TrajectoryLog::new(2, 1);
        for k in 0..3 {
            record_period(&mut log, k);
        }
    }
}
