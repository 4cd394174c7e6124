//! A counting global allocator for tests and benches that assert "no heap allocation per
//! step". It forwards every call to the system allocator and, while counting is on for the
//! calling thread, counts allocations (a `realloc` counts as one) and frees. Per thread, so
//! the test harness's other threads do not disturb a count.
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: alloc_count::Counting = alloc_count::Counting;
//!
//! let (_, n) = alloc_count::counted(|| controller.step(t, &y));
//! assert_eq!(n.allocs, 0);
//! ```
//!
//! The one crate of the workspace with `unsafe` outside the C ABI: `GlobalAlloc` is an unsafe
//! trait.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Install with `#[global_allocator]` in the test or bench binary.
pub struct Counting;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
    static FREES: Cell<u64> = const { Cell::new(0) };
}

fn bump(counter: &'static std::thread::LocalKey<Cell<u64>>) {
    // `try_with`: the allocator also runs while thread-locals are torn down.
    let _ = ON.try_with(|on| {
        if on.get() {
            let _ = counter.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: every method forwards to the system allocator with the caller's arguments; counting
// touches only thread-local cells, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump(&ALLOCS);
        // SAFETY: the caller's contract is `GlobalAlloc::alloc`'s.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        bump(&FREES);
        // SAFETY: the caller's contract is `GlobalAlloc::dealloc`'s.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump(&ALLOCS);
        // SAFETY: the caller's contract is `GlobalAlloc::realloc`'s.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Heap calls made by the calling thread while counting was on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Allocations, reallocations included.
    pub allocs: u64,
    pub frees: u64,
}

/// Runs `f` with counting on for this thread and returns its result and what it did to the
/// heap. Only meaningful when [`Counting`] is the global allocator.
pub fn counted<R>(f: impl FnOnce() -> R) -> (R, Counts) {
    ALLOCS.with(|a| a.set(0));
    FREES.with(|a| a.set(0));
    ON.with(|on| on.set(true));
    let r = f();
    ON.with(|on| on.set(false));
    let counts = Counts {
        allocs: ALLOCS.with(Cell::get),
        frees: FREES.with(Cell::get),
    };
    (r, counts)
}
