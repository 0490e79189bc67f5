//! A global allocator that turns one oversized allocation into a crash.
//!
//! A parser that trusts a size field in its input (a PNG header declaring
//! 100000 × 100000 pixels) can ask for gigabytes from a 69-byte file; with
//! memory overcommit that may even succeed and pass unnoticed. Any single
//! request above [`LIMIT`] is reported on stderr and aborts the process, so
//! AFL records the input as a crash.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;

/// Largest single allocation a fuzz target may make: 512 MiB, above the
/// largest buffer the loaders allow themselves (the map loader's
/// `MAX_PIXELS` of 100 M pixels at 4 channels is 400 MB), far below what a
/// forged header asks for (10 GB for a 69-byte PNG before the bound).
pub const LIMIT: usize = 512 << 20;

/// [`System`] with the [`LIMIT`] check.
pub struct Capped;

impl Capped {
    fn check(layout: Layout) {
        if layout.size() > LIMIT {
            // No allocation here: a fixed message, then abort.
            let _ = std::io::stderr().write_all(b"fuzz: single allocation above the limit\n");
            std::process::abort();
        }
    }
}

// SAFETY: every call is forwarded unchanged to `System` after a size check
// that either returns or aborts.
unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        Self::check(layout);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        Self::check(layout);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        Self::check(Layout::from_size_align(new_size, layout.align()).unwrap_or(layout));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Capped = Capped;
