//! A counting global allocator for the no-allocation tests: a test binary that declares
//! `mod counting;` counts the heap allocations its test makes inside [`allocations_in`].
//!
//! Only the calling thread counts, into its own counter: the harness allocates on its threads
//! meanwhile (its "running for over 60 seconds" notices on a loaded machine were once counted),
//! and the tests of one binary run side by side.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

std::thread_local! {
    static COUNTED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // `try_with`: a thread being torn down has no counter left, and allocates uncounted.
        if COUNTED.try_with(Cell::get).unwrap_or(false) {
            let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The heap allocations `body` made on this thread (nested calls count into the outer one too).
pub fn allocations_in(body: impl FnOnce()) -> usize {
    let was_counting = COUNTED.with(|c| c.replace(true));
    let before = ALLOCATIONS.with(Cell::get);
    body();
    let after = ALLOCATIONS.with(Cell::get);
    COUNTED.with(|c| c.set(was_counting));
    after - before
}
