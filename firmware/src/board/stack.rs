//! Stack high-water mark by painting: at boot every word between the stack's
//! lower end (`_stack_end`: cortex-m-rt puts it just above the statics) and
//! the current stack pointer is set to a pattern; the lowest word that no
//! longer holds it marks the deepest the stack has reached.

use core::ptr::{addr_of, read_volatile, write_volatile};

const PAINT: u32 = 0xC0DE_5AFE;

extern "C" {
    static _stack_end: u32;
    static _stack_start: u32;
}

// Linker symbols: only their addresses are taken.
fn bottom() -> usize {
    addr_of!(_stack_end) as usize
}

fn top() -> usize {
    addr_of!(_stack_start) as usize
}

/// Paint the free stack below the current frame (keeping 64 bytes).
pub fn paint() {
    let sp = cortex_m::register::msp::read() as usize;
    let mut a = bottom();
    while a + 4 <= sp - 64 {
        // SAFETY: [_stack_end, sp - 64) is stack memory below every active
        // frame; nothing else lives there.
        unsafe { write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
}

/// Bytes of stack ever used since [`paint`].
pub fn used() -> u32 {
    let mut a = bottom();
    let top = top();
    // SAFETY: reads of the stack region [_stack_end, _stack_start).
    while a < top && unsafe { read_volatile(a as *const u32) } == PAINT {
        a += 4;
    }
    (top - a) as u32
}

/// Bytes of the stack region.
pub fn size() -> u32 {
    (top() - bottom()) as u32
}
