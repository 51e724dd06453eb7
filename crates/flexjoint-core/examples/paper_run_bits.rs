//! The paper's run (proposed controller, both disturbances, Ts = 1e-4 s, 10 s) with a digest of
//! every bit of its trajectory (state and tau_m of each period), to compare the std build (the
//! platform's sine) with the no_std build (the libm crate's):
//!
//!     cargo run -q --release -p flexjoint-core --example paper_run_bits
//!     cargo run -q --release -p flexjoint-core --example paper_run_bits --no-default-features
//!
//! Prints the build, the digest, the final state and the first period whose bits differ from a
//! reference digest file when one is given (`-- FILE` writes or compares per-period digests).

use flexjoint_core::sim::{Recorder, Sample};
use flexjoint_core::{run, Controller, ControllerConfig, Disturbances, PlantParams, SimConfig};

/// FNV-1a over the bits of each period's state and torque, and per period (to find where two
/// builds part).
struct Digest {
    all: u64,
    periods: Vec<u64>,
    last: [f64; 4],
}

fn fnv(mut h: u64, bits: u64) -> u64 {
    for byte in bits.to_le_bytes() {
        h ^= byte as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

impl Recorder for Digest {
    fn record(&mut self, s: &Sample) {
        let mut h = 0xcbf29ce484222325;
        for v in s.x.iter().chain([s.out.tau_m].iter()) {
            h = fnv(h, v.to_bits());
        }
        self.all = fnv(self.all, h);
        self.periods.push(h);
        self.last = *s.x;
    }
}

fn main() {
    let ts = 1e-4;
    let mut controller = Controller::new(&ControllerConfig::paper_proposed(ts)).unwrap();
    let sim = SimConfig { ts, substeps: 1, steps: 100_000, x0: [0.0; 4], max_abs: 1e6 };
    let mut digest = Digest { all: 0xcbf29ce484222325, periods: Vec::with_capacity(sim.steps), last: [0.0; 4] };
    let outcome = run(&PlantParams::PAPER, &mut controller, &sim, &Disturbances::paper_both(), &mut digest);
    let build = if cfg!(feature = "std") { "std (platform sine)" } else { "no_std (libm crate sine)" };
    println!("{build}: {} periods, digest {:016x}, x at the last period = {:?}", outcome.steps, digest.all, digest.last);
    if let Some(path) = std::env::args().nth(1) {
        let text: String = digest.periods.iter().map(|h| format!("{h:016x}\n")).collect();
        match std::fs::read_to_string(&path) {
            Err(_) => std::fs::write(&path, text).unwrap(),
            Ok(reference) => {
                let first = reference.lines().zip(text.lines()).position(|(a, b)| a != b);
                match first {
                    None => println!("every period bit-identical to {path}"),
                    Some(k) => println!("first period differing from {path}: k = {k} (t = {:.4} s)", k as f64 * ts),
                }
            }
        }
    }
}
