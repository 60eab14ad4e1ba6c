//! The stack's deepest use, measured on the target: paint the free RAM, run, scan for the lowest word that
//! no longer holds the paint. Nothing is allocated, so between the end of static data and the stack pointer
//! nothing else lives.

use core::ptr::addr_of;
use core::sync::atomic::{AtomicUsize, Ordering};

/// The word the unused stack is filled with; the first word from the bottom that differs marks the peak.
pub const PAINT: u32 = 0xDEAD_BEEF;

extern "C" {
    /// cortex-m-rt: the first byte after .bss/.uninit (the start of the heap, unused here), where the stack
    /// could grow down to.
    static __sheap: u32;
    /// cortex-m-rt: the initial stack pointer (the end of RAM).
    static _stack_start: u32;
    /// cortex-m-rt: the start of .data, the first section in RAM.
    static __sdata: u32;
}

/// The RAM every firmware must fit in, static data and the stack's peak together (a small Cortex-M4F's; run.sh's
/// footprint.py checks the same from the ELF).
pub const RAM_BUDGET: usize = 32 * 1024;

/// Bytes of static data in RAM: .data, .bss and .uninit, from the start of RAM to the end of static data.
pub fn static_bytes() -> usize {
    addr_of!(__sheap) as usize - addr_of!(__sdata) as usize
}

/// The deepest stack use of the phases measured so far (each phase repaints after it is measured).
static DEEPEST: AtomicUsize = AtomicUsize::new(0);

/// Bytes the first [`paint_stack`] painted (the RAM the stack could still grow into at start-up).
static PAINTED: AtomicUsize = AtomicUsize::new(0);

/// What the first [`paint_stack`] painted.
pub fn painted_bytes() -> usize {
    PAINTED.load(Ordering::Relaxed)
}

/// Keeps the running maximum of the phase peaks; returns it.
pub fn record_peak(peak: usize) -> usize {
    DEEPEST.fetch_max(peak, Ordering::Relaxed).max(peak)
}

/// Fills the free RAM between the end of static data and the current stack pointer with [`PAINT`].
/// Always inlined into its caller, whose frame is already allocated, so it writes only below every live frame
/// and calls nothing. Returns the number of bytes painted.
#[inline(always)]
pub fn paint_stack() -> usize {
    let sp: usize;
    // SAFETY: reads the stack pointer into a register; no memory is touched.
    unsafe { core::arch::asm!("mov {}, sp", out(reg) sp, options(nomem, nostack, preserves_flags)) };
    let bottom = addr_of!(__sheap) as usize;
    // Leave a few words under the current frame for the loop's own spills.
    let top = sp - 64;
    let mut p = bottom;
    while p < top {
        // SAFETY: [bottom, top) is RAM below every live stack frame and above all static data: nothing lives
        // there (no heap is used).
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    let painted = top - bottom;
    // The first call's extent: the free RAM at start-up.
    let _ = PAINTED.compare_exchange(0, painted, Ordering::Relaxed, Ordering::Relaxed);
    painted
}

/// Bytes of stack used at the deepest point since the last [`paint_stack`]: from the initial stack pointer
/// down to the lowest word that no longer holds the paint.
pub fn peak_stack() -> usize {
    let bottom = addr_of!(__sheap) as usize;
    let start = addr_of!(_stack_start) as usize;
    let mut p = bottom;
    // SAFETY: every read is inside [bottom, start), RAM this program owns.
    while p < start && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    start - p
}

/// Prints and records a phase's peak, then repaints for the next phase.
#[inline(always)]
pub fn phase_done(name: &str) {
    let peak = peak_stack();
    record_peak(peak);
    crate::say!("STACK part={} peak={}", name, peak);
    paint_stack();
}
