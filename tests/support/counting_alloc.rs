//! A global allocator that counts allocations, for the tests that check a hot path allocates
//! nothing. Include it with `#[path = "support/counting_alloc.rs"] mod counting_alloc;` in a
//! test binary of its own (the allocator is global to the binary), never in the shared one of
//! `tests/it/`: there it would count the allocations of the tests running beside it.
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations so far in this test binary.
pub fn allocations() -> usize {
    ALLOCS.load(Ordering::Relaxed)
}
