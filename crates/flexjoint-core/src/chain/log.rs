//! The trajectory log of a chain's run: every `decimate`-th period, the time and, for each
//! joint, the columns of the one-link log (`q[0]`, `tau_m[2]`, ...).

use super::closed_loop::JointLanes;
use crate::lane::Lane;
use crate::sim::{Recorder, Sample};
use crate::trajectory::TrajectoryLog;

/// The signals logged per joint: the one-link log's columns after `t`.
pub fn signals() -> &'static [&'static str] {
    &TrajectoryLog::NAMES[1..]
}

/// A chain's log kept in memory, one vector per column, reserved up front for every period.
#[derive(Debug, Clone, PartialEq)]
pub struct JointsLog {
    n: usize,
    decimate: usize,
    /// `t`, then joint 0's signals, joint 1's, ...
    columns: Vec<Vec<f64>>,
}

impl JointsLog {
    /// A log of `n` joints with room for `steps` periods recorded every `decimate`-th.
    pub fn new(n: usize, steps: usize, decimate: usize) -> Self {
        let decimate = decimate.max(1);
        let rows = steps.div_ceil(decimate);
        JointsLog { n, decimate, columns: (0..1 + n * signals().len()).map(|_| Vec::with_capacity(rows)).collect() }
    }

    /// The column names: `t`, then `q[0]`, `dq[0]`, ... for joint 0, then joint 1's, ...
    pub fn names(&self) -> Vec<String> {
        let per_joint = (0..self.n).flat_map(|j| signals().iter().map(move |s| format!("{s}[{j}]")));
        core::iter::once("t".to_string()).chain(per_joint).collect()
    }

    /// The columns, in the order of [`JointsLog::names`].
    pub fn into_columns(self) -> Vec<Vec<f64>> {
        self.columns
    }

    /// Rows recorded.
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Recorder<JointLanes> for JointsLog {
    fn record(&mut self, s: &Sample<JointLanes>) {
        if s.k % self.decimate != 0 {
            return;
        }
        let o = s.out;
        let lanes = [s.x[0], s.x[1], s.x[2], s.x[3], o.q_d, o.th_d, o.tau, o.u0, o.u_d, o.tau_m, o.sigma, o.dhat];
        self.columns[0].push(s.t);
        let mut column = 1;
        for joint in 0..self.n {
            for signal in lanes {
                self.columns[column].push(signal.lane(joint));
                column += 1;
            }
        }
    }
}
