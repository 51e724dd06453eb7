//! The controller the tests start from: the paper's proposed composition (eq. 27 gains, B0,
//! d_max) with the link and DOB gains of docs/tuning.md, q_d = 1 rad from t = 0. Tests change
//! the fields they are about with struct-update syntax.
#![allow(dead_code)]

use flexjoint_core::control::{DobInput, DobParams, IsmcParams, LinkPd, MotorLaw, Switching};
use flexjoint_core::{ControllerConfig, PlantParams, Signal, Term, TermKind};

pub fn term(kind: TermKind, amplitude: f64) -> Term {
    Term { kind, amplitude, omega: 0.0, phase: 0.0, t0: 0.0 }
}

pub fn signal(field: &'static str, kind: TermKind, amplitude: f64) -> Signal {
    Signal::new(field, &[term(kind, amplitude)]).unwrap()
}

pub fn proposed(ts: f64) -> ControllerConfig {
    ControllerConfig {
        ts,
        model: PlantParams::PAPER,
        b0: 0.11,
        reference: signal("reference.q_d", TermKind::Step, 1.0),
        link: LinkPd { kp: 1.0, kd: 0.3 },
        dob: Some(DobParams { order: 2, cutoff: 50.0, input: DobInput::Command }),
        gravity_ff: false,
        motor: MotorLaw::Paper { kp_prime: -10.0, kd: -5.0, kf: -5.0 },
        ismc: Some(IsmcParams { d_max: 110.0, switching: Switching::Sign }),
        tau_max: None,
    }
}
