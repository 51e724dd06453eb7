//! The paper's run (proposed controller, both disturbances, Ts = 1e-4 s, 10 s) with a digest of
//! every bit of its trajectory (state and tau_m of each period), to compare the std build with
//! the no_std build. Both use the crate's own sine (`lane::sine`), so they must agree bit for
//! bit; `make test-embedded` runs
//!
//!     cargo run -q --release -p flexjoint-core --example paper_run_bits -- FILE
//!     cargo run -q --release -p flexjoint-core --example paper_run_bits --no-default-features -- FILE
//!
//! Prints the build, the digest, the final state and, given `FILE`, writes the per-period digests
//! to it when it does not exist, or else compares them with it: the first period whose bits
//! differ is printed and the exit status is 1.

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
    let build = if cfg!(feature = "std") { "std" } else { "no_std" };
    println!("{build}: {} periods, digest {:016x}, x at the last period = {:?}", outcome.steps, digest.all, digest.last);
    if let Some(path) = std::env::args().nth(1) {
        let text: String = digest.periods.iter().map(|h| format!("{h:016x}\n")).collect();
        match std::fs::read_to_string(&path) {
            Err(_) => std::fs::write(&path, text).unwrap(),
            Ok(reference) => {
                let first = reference.lines().zip(text.lines()).position(|(a, b)| a != b);
                match first {
                    None => println!("every period bit-identical to {path}"),
                    Some(k) => {
                        println!("first period differing from {path}: k = {k} (t = {:.4} s)", k as f64 * ts);
                        std::process::exit(1);
                    }
                }
            }
        }
    }
}
