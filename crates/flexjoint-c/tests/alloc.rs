//! A step through the C ABI does not allocate: a counting global allocator (per thread) sees no
//! allocation while stepping. Creating the controller may allocate.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::CString;

use flexjoint::{flexjoint_controller_free, flexjoint_controller_new, flexjoint_controller_reset, flexjoint_controller_step, FlexjointOutput};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_and_reset_do_not_allocate() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper/proposed_both.toml")).unwrap();
    let text = CString::new(text).unwrap();
    let h = unsafe { flexjoint_controller_new(text.as_ptr(), std::ptr::null_mut(), 0) };
    assert!(!h.is_null());
    let mut out = FlexjointOutput::default();
    let mut sum = 0.0;
    let before = ALLOCATIONS.with(|n| n.get());
    for k in 0..10_000 {
        let rc = unsafe { flexjoint_controller_step(h, k as f64 * 1e-4, 0.9, 0.1, 1.0, -0.2, &mut out, std::mem::size_of::<FlexjointOutput>()) };
        assert_eq!(rc, 0);
        sum += out.tau_m;
        if k == 5000 {
            assert_eq!(unsafe { flexjoint_controller_reset(h) }, 0);
        }
    }
    let allocations = ALLOCATIONS.with(|n| n.get()) - before;
    assert!(sum.is_finite());
    assert_eq!(allocations, 0, "{allocations} allocations in 10,000 steps");
    unsafe { flexjoint_controller_free(h) };
}
