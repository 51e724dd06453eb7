//! Batches of chain runs: parameter sweeps and Monte Carlo studies of a robot with n joints.
//!
//! A chain's run already fills the lanes with its joints ([`ChainLoop`]), so runs go side by
//! side across threads, not lanes: each run is one task of the rayon pool (with the `parallel`
//! feature), built on demand from its source and run through [`ChainLoop::advance`], which gives
//! the single run's results bit for bit whatever the pieces. Progress and cancellation are the
//! one-link batch's ([`Control`]).

use core::sync::atomic::Ordering;

use super::closed_loop::ChainLoop;
use super::{ChainError, MAX_JOINTS};
use crate::batch::Control;
use crate::metrics::{Metrics, MetricsSummary};
use crate::sim::Divergence;

/// How often (in control periods) a run looks at the cancel flag: a seven-joint period costs
/// about fifty one-link periods, so this is the one-link batch's check in time.
const CANCEL_CHECK: usize = 256;

/// The runs of a chain batch: run `i` -> its closed loop.
pub trait ChainSource: Sync {
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    fn chain_loop(&self, run: usize) -> Result<ChainLoop, ChainError>;
}

impl ChainSource for [ChainLoop] {
    fn len(&self) -> usize {
        <[ChainLoop]>::len(self)
    }
    fn chain_loop(&self, run: usize) -> Result<ChainLoop, ChainError> {
        Ok(self[run])
    }
}

/// The result of one chain run of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChainRow {
    /// Each joint's metrics (joints past the chain's n: empty).
    pub metrics: [MetricsSummary; MAX_JOINTS],
    /// Control periods run.
    pub steps: usize,
    /// The joint and signal that left their bounds, if one did.
    pub divergence: Option<(usize, Divergence)>,
    /// False if the batch was cancelled before this run finished (the row is then empty).
    pub completed: bool,
}

/// One run into its row, in pieces of [`CANCEL_CHECK`] periods; left not completed if the
/// batch is cancelled or the run cannot be built.
fn run_one(source: &(impl ChainSource + ?Sized), run: usize, row: &mut ChainRow, control: &Control) {
    let Ok(closed_loop) = source.chain_loop(run) else { return };
    let mut metrics = Metrics::lanes(closed_loop.window_start, closed_loop.model.ts);
    let mut run = closed_loop.start();
    while run.data.periods < closed_loop.steps && run.divergence.is_none() {
        if control.cancel.load(Ordering::Relaxed) {
            return;
        }
        let until = run.data.periods.saturating_add(CANCEL_CHECK);
        closed_loop.advance(&mut run, &mut metrics, until);
    }
    for (joint, summary) in row.metrics.iter_mut().enumerate().take(closed_loop.n()) {
        *summary = metrics.lane(joint).summary();
    }
    (row.steps, row.divergence, row.completed) = (run.data.periods, run.divergence, true);
    control.done.fetch_add(1, Ordering::Relaxed);
}

/// Runs every run of `source` into `rows` (`rows.len() == source.len()`), on the current thread
/// (or, with the `parallel` feature, on the rayon pool the call is made in). Rows do not depend
/// on the threads.
pub fn run_chains(source: &(impl ChainSource + ?Sized), rows: &mut [ChainRow], control: &Control) {
    assert_eq!(rows.len(), source.len(), "one row per run");
    #[cfg(feature = "parallel")]
    {
        use rayon::prelude::*;
        rows.par_iter_mut().enumerate().for_each(|(run, row)| run_one(source, run, row, control));
    }
    #[cfg(not(feature = "parallel"))]
    for (run, row) in rows.iter_mut().enumerate() {
        run_one(source, run, row, control);
    }
}

/// The stack of each thread of [`run_chains_threads`]'s pool: a chain's run takes a frame of
/// 1.8 MiB in a debug build, more than rayon's default of 2 MiB leaves beside the pool's own
/// frames ([`ChainLoop`]; docs/architecture.md, "Debug builds"). Address space only: a
/// thread's pages are mapped as it touches them, about 12 KiB of them in an optimised build.
#[cfg(feature = "parallel")]
const POOL_STACK: usize = 8 << 20;

/// [`run_chains`] on a rayon pool of `threads` threads (0: one per core), each with a stack
/// that holds a run in a debug build too ([`POOL_STACK`]).
#[cfg(feature = "parallel")]
pub fn run_chains_threads(
    source: &(impl ChainSource + ?Sized),
    rows: &mut [ChainRow],
    control: &Control,
    threads: usize,
) -> Result<(), rayon::ThreadPoolBuildError> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).stack_size(POOL_STACK).build()?;
    pool.install(|| run_chains(source, rows, control));
    Ok(())
}
