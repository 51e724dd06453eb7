//! DOB filter design: ZOH discretisation against closed forms, DC gains exactly 1.

use flexjoint_core::control::{Dob, DobInput, DobParams};
use flexjoint_core::filter::{Continuous, Discrete, FilterState};
use flexjoint_core::PlantParams;

fn dob(order: usize, cutoff: f64, ts: f64) -> Dob {
    Dob::new(&DobParams { order, cutoff, input: DobInput::Command }, &PlantParams::PAPER, ts).unwrap()
}

#[test]
fn both_dob_filters_have_unit_dc_gain() {
    for order in 1..=6 {
        for cutoff in [5.0, 50.0, 500.0] {
            for ts in [1e-5, 1e-4, 1e-3] {
                let d = dob(order, cutoff, ts);
                let (q, q_gn_inv) = d.filters();
                for (name, f) in [("Q", q), ("QGinv", q_gn_inv)] {
                    let gain = f.dc_gain();
                    assert!((gain - 1.0).abs() < 1e-12, "{name} m={order} w={cutoff} Ts={ts}: DC gain {gain}");
                }
            }
        }
    }
}

#[test]
fn first_order_lag_matches_closed_form_zoh() {
    let (w, ts) = (50.0_f64, 1e-3);
    let f = Discrete::zoh(&Continuous::lag_chain(1, w), ts);
    let a = (-w * ts).exp();
    assert!((f.a[0][0] - a).abs() < 1e-15);
    assert!((f.b[0] * f.c[0] - (1.0 - a)).abs() < 1e-15);
}

#[test]
fn continuous_q_gn_inv_is_q_over_gn() {
    // At DC Q = 1 and G_n = K/K = 1; check the continuous realisation's DC gain too.
    let p = PlantParams::PAPER;
    let w = 30.0;
    let section = Continuous::biquad(w * p.m / p.d, w, w * p.k / p.d, p.k / p.d + w, w * p.k / p.d);
    let sys = Continuous::lag_chain(2, w).then(&section).unwrap();
    assert_eq!(sys.n, 4);
    assert!((sys.dc_gain() - 1.0).abs() < 1e-12);
}

#[test]
fn step_response_of_q_settles_at_one() {
    let f = Discrete::zoh(&Continuous::lag_chain(3, 20.0), 1e-3);
    let mut s = FilterState::default();
    for _ in 0..5_000 {
        f.advance(&mut s, 1.0);
    }
    assert!((f.output(&s, 1.0) - 1.0).abs() < 1e-12);
    // started at rest, a filter stays there
    let r = f.rest(0.7);
    let mut moved = r;
    f.advance(&mut moved, 0.7);
    for i in 0..f.n {
        assert!((moved.x[i] - r.x[i]).abs() < 1e-14);
    }
}

#[test]
fn dob_rejects_out_of_range_order() {
    let err = Dob::new(&DobParams { order: 0, cutoff: 10.0, input: DobInput::Command }, &PlantParams::PAPER, 1e-4)
        .unwrap_err();
    assert_eq!(err.field, "controller.dob.order");
    let err = Dob::new(&DobParams { order: 7, cutoff: 10.0, input: DobInput::Command }, &PlantParams::PAPER, 1e-4)
        .unwrap_err();
    assert_eq!(err.field, "controller.dob.order");
    let err = Dob::new(&DobParams { order: 2, cutoff: -1.0, input: DobInput::Command }, &PlantParams::PAPER, 1e-4)
        .unwrap_err();
    assert_eq!(err.field, "controller.dob.cutoff");
}

#[test]
fn unrolled_per_order_steps_equal_the_general_ones_bit_for_bit() {
    // The DOB's per-step path uses output_n/advance_n for its order; they must be the loops of
    // output/advance exactly.
    let d = dob(2, 50.0, 1e-4);
    let (q, qg) = d.filters();
    let (mut a, mut b) = (q.rest(0.3), q.rest(0.3));
    let (mut c, mut e) = (qg.rest(0.3), qg.rest(0.3));
    for k in 0..200 {
        let u = (k as f64 * 0.37).sin();
        assert_eq!(q.output(&a, u).to_bits(), q.output_n::<2>(&b, u).to_bits());
        assert_eq!(qg.output(&c, u).to_bits(), qg.output_n::<3>(&e, u).to_bits());
        q.advance(&mut a, u);
        q.advance_n::<2>(&mut b, u);
        qg.advance(&mut c, u);
        qg.advance_n::<3>(&mut e, u);
        assert_eq!(a, b);
        assert_eq!(c, e);
    }
}
