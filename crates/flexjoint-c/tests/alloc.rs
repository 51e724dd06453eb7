//! A step through the C ABI does not allocate: a counting global allocator (per thread) sees no
//! allocation while stepping. Creating the controller may allocate.

use std::ffi::CString;

#[path = "../../flexjoint-core/tests/counting_alloc/mod.rs"]
mod counting_alloc;

use counting_alloc::allocations_in;

use flexjoint::{flexjoint_controller_free, flexjoint_controller_new, flexjoint_controller_reset, flexjoint_controller_step, FlexjointOutput};

#[test]
fn step_and_reset_do_not_allocate() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper/proposed_both.toml")).unwrap();
    let text = CString::new(text).unwrap();
    let h = unsafe { flexjoint_controller_new(text.as_ptr(), std::ptr::null_mut(), 0) };
    assert!(!h.is_null());
    let mut out = FlexjointOutput::default();
    let mut sum = 0.0;
    let allocations = allocations_in(|| {
        for k in 0..10_000 {
            let rc = unsafe { flexjoint_controller_step(h, k as f64 * 1e-4, 0.9, 0.1, 1.0, -0.2, &mut out, std::mem::size_of::<FlexjointOutput>()) };
            assert_eq!(rc, 0);
            sum += out.tau_m;
            if k == 5000 {
                assert_eq!(unsafe { flexjoint_controller_reset(h) }, 0);
            }
        }
    });
    assert!(sum.is_finite());
    assert_eq!(allocations, 0, "{allocations} allocations in 10,000 steps");
    unsafe { flexjoint_controller_free(h) };
}

#[test]
fn a_robots_step_and_reset_do_not_allocate() {
    use flexjoint::robot::{flexjoint_robot_free, flexjoint_robot_new, flexjoint_robot_reset, flexjoint_robot_step};
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/n_joints/seven_joint.toml")).unwrap();
    let text = CString::new(text).unwrap();
    let h = unsafe { flexjoint_robot_new(text.as_ptr(), std::ptr::null_mut(), 0) };
    assert!(!h.is_null());
    let mut out = [FlexjointOutput::default(); 7];
    let (q, dq, th, dth) = ([0.1; 7], [0.0; 7], [0.12; 7], [0.01; 7]);
    let mut sum = 0.0;
    let allocations = allocations_in(|| {
        for k in 0..5_000 {
            let rc = unsafe {
                flexjoint_robot_step(h, k as f64 * 5e-4, q.as_ptr(), dq.as_ptr(), th.as_ptr(), dth.as_ptr(), 7, out.as_mut_ptr(), std::mem::size_of::<FlexjointOutput>())
            };
            assert_eq!(rc, 0);
            sum += out.iter().map(|o| o.tau_m).sum::<f64>();
            if k == 2500 {
                assert_eq!(unsafe { flexjoint_robot_reset(h) }, 0);
            }
        }
    });
    assert!(sum.is_finite());
    assert_eq!(allocations, 0, "{allocations} allocations in 5,000 steps");
    unsafe { flexjoint_robot_free(h) };
}
