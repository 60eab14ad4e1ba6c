//! Instruction counts under QEMU's `-icount shift=0` (cycle counts on a board), read from SysTick.
//!
//! With `-icount shift=0` QEMU advances its virtual clock by exactly 1 ns per guest instruction, and the
//! MPS2 board's SysTick counts the 25 MHz processor clock on that virtual clock: one tick per 40 instructions,
//! the same count on every run and every host. (QEMU does not model the DWT cycle counter, so SysTick is the
//! only counter there is; and a count of instructions is not one of cycles: on silicon, wait states, FPU
//! latencies and branch refills make a cycle count larger.) Without `-icount` the ticks follow the host's
//! clock and mean nothing; `run.sh` passes the flag.
//!
//! The 24-bit counter wraps every 2^24 ticks (671 M instructions); the SysTick exception counts the wraps
//! (the firmware's handler calls [`wrapped`]).

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// The reload value: the whole 24-bit range.
const RELOAD: u32 = 0x00FF_FFFF;
/// What a count counts: under QEMU `-icount shift=0` on mps2-an386 (1 ns per instruction, a 25 MHz clock) a
/// tick is 40 instructions; on a board SysTick counts core clock cycles.
#[cfg(not(feature = "stm32f4"))]
pub const UNIT: &str = "instructions";
/// Units per SysTick tick.
#[cfg(not(feature = "stm32f4"))]
pub const PER_TICK: u64 = 40;
/// What a count counts: on a board SysTick counts core clock cycles.
#[cfg(feature = "stm32f4")]
pub const UNIT: &str = "cycles";
/// Units per SysTick tick.
#[cfg(feature = "stm32f4")]
pub const PER_TICK: u64 = 1;

static WRAPS: AtomicU32 = AtomicU32::new(0);

/// Counts one wrap of the counter: call it from the SysTick exception handler.
pub fn wrapped() {
    WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Starts SysTick on the processor clock, counting down from the full range with its exception on.
pub fn start(syst: &mut SYST) {
    syst.disable_counter();
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
    // Cleared, the counter reads 0 until its first tick loads the reload value: wait for that, or the first
    // reading would count as a whole period.
    while SYST::get_current() == 0 {}
}

/// Takes the core peripherals and [`start`]s their SysTick; `false` if they were taken before (then nothing
/// can be counted).
pub fn take_and_start() -> bool {
    match cortex_m::Peripherals::take() {
        Some(mut p) => {
            start(&mut p.SYST);
            true
        }
        None => false,
    }
}

/// Ticks since [`start`]: wraps × 2^24 + the count down so far, read so that a wrap between the two reads
/// cannot tear it.
pub fn now() -> u64 {
    loop {
        let wraps = WRAPS.load(Ordering::Relaxed);
        let current = SYST::get_current();
        if WRAPS.load(Ordering::Relaxed) == wraps {
            return wraps as u64 * (RELOAD as u64 + 1) + (RELOAD - current) as u64;
        }
    }
}

/// [`UNIT`]s since `t0`, a [`now`] reading.
pub fn since(t0: u64) -> u64 {
    (now() - t0) * PER_TICK
}

/// The [`UNIT`]s `f` took, to the tick (plus the few instructions of one [`now`]).
pub fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let t0 = now();
    let r = f();
    (r, since(t0))
}
