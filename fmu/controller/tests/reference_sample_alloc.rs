//! `Reference::sample` runs in the control loop (about `Np` calls per step): it must not touch
//! the heap. A counting global allocator, per thread, checks it.

use quad_controller::{Reference, ReferenceConfig, Tuning};
use quad_plant::QuadParams;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

#[test]
fn sample_does_not_allocate() {
    let model = QuadParams::default();
    let plain = Reference::new(&ReferenceConfig::default(), &model).unwrap();
    let cfg = ReferenceConfig::for_tuning(&Tuning::default_tuning(), &model).unwrap();
    let bound_aware = Reference::new(&cfg, &model).unwrap();
    let before = allocations();
    let mut sum = 0.0;
    for r in [&plain, &bound_aware] {
        for k in -10..1100 {
            let s = r.sample(k as f64 * 0.01);
            sum += s.eta_ddot[0] + s.thrust;
        }
    }
    let after = allocations();
    assert!(sum.is_finite());
    // The counter does count.
    let v = std::hint::black_box(vec![sum; 4]);
    assert_eq!(allocations(), after + 1, "{v:?}");
    assert_eq!(
        after - before,
        0,
        "sample allocated {} times",
        after - before
    );
}
