//! The controller the tests start from: `ControllerConfig::paper_proposed`, the paper's
//! proposed composition (eq. 27 gains, B0, d_max) with the link and DOB gains of
//! docs/tuning.md, q_d = 1 rad from t = 0. Tests change the fields they are about with
//! struct-update syntax.
#![allow(dead_code)]

use flexjoint_core::{ControllerConfig, Signal, Term, TermKind};

pub fn term(kind: TermKind, amplitude: f64) -> Term {
    Term::level(kind, amplitude)
}

pub fn signal(field: &'static str, kind: TermKind, amplitude: f64) -> Signal {
    Signal::new(field, &[term(kind, amplitude)]).unwrap()
}

pub fn proposed(ts: f64) -> ControllerConfig {
    ControllerConfig::paper_proposed(ts)
}
