//! Criterion benchmark of one period of the proposed controller alone (no plant): link law,
//! DOB (order 2), IDA-PBC eq. 27, ISMC, inertia reduction eq. 2. Target: <= 100 ns.
//! The same period through the fault-safe wrapper (`GuardedController`: checks, the copy of
//! the controller it rolls back to on a bad signal, the limits), for its cost against the bare
//! step. Run: `cargo bench -p flexjoint-bench --bench controller_step`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use flexjoint_bench::Setup;
use flexjoint_core::{Controller, FaultStatus, GuardParams, GuardedController};

fn controller_step(c: &mut Criterion) {
    let setup = Setup::proposed_both(1e-4, 1);
    let mut controller = Controller::new(&setup.controller).unwrap();
    let mut k = 0u64;
    // A measurement near the operating point; the controller state (filters, z4) evolves.
    let x = [0.98, 0.01, 1.05, -0.02];
    c.bench_function("proposed controller step", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * 1e-4;
            black_box(controller.step(black_box(t), black_box(&x)))
        })
    });
    let mut guarded = GuardedController::new(&setup.controller, &GuardParams::DEFAULT).unwrap();
    let mut k = 0u64;
    c.bench_function("proposed controller step, guarded", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * 1e-4;
            black_box(guarded.step(black_box(t), black_box(&x)))
        })
    });
    assert_eq!(guarded.status(), FaultStatus::Ok, "the guarded step was measured on good steps");
}

criterion_group!(benches, controller_step);
criterion_main!(benches);
