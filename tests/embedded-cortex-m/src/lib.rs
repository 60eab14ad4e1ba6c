//! What the Cortex-M4F firmwares share: the two scenarios (also compiled into the host test by path), the
//! printing of exact floats, the stack measurement and the choice of log transport.
//!
//! Two firmwares use it: `src/main.rs` (a host-trained DQN agent answers, then fresh DQN agents learn
//! FrozenLake on the device) and `src/bin/reinforce.rs` (a softmax-PQC REINFORCE agent learns a chain).
//! A third, `src/bin/bench.rs` (binary `icount`), counts the instructions of one forward pass, gradient and
//! DQN update. Each prints one fact per line, through semihosting by default or, with the `defmt` feature, as
//! defmt frames over semihosting that `defmt-print` turns back into the same lines; the `stm32f4` feature
//! builds them for an STM32F407 board, logging defmt over RTT.

#![no_std]

pub mod chain;
pub mod clock;
pub mod report;
pub mod scenario;
pub mod stack;

#[cfg(not(defmt_log))]
#[doc(hidden)]
pub use cortex_m_semihosting as _semihosting;
// The global defmt logger: frames over semihosting's stdout (a formatted semihosting print would corrupt them)
// under QEMU, over RTT on a board.
#[cfg(defmt_log)]
#[doc(hidden)]
pub use defmt as _defmt;
#[cfg(feature = "stm32f4")]
use defmt_rtt as _;
#[cfg(feature = "defmt")]
use defmt_semihosting as _;

/// Prints one line: `hprintln!` over semihosting, or with the `defmt` or `stm32f4` feature `defmt::println!`
/// (the format string is then interned in the ELF and only its index and the arguments' bytes leave the
/// device). Arguments must be integers, `&str` or [`report::F`], which both transports format.
#[cfg(not(defmt_log))]
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::_semihosting::hprintln!($($t)*) };
}

/// Prints one line: `hprintln!` over semihosting, or with the `defmt` or `stm32f4` feature `defmt::println!`
/// (the format string is then interned in the ELF and only its index and the arguments' bytes leave the
/// device). Arguments must be integers, `&str` or [`report::F`], which both transports format.
#[cfg(defmt_log)]
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::_defmt::println!($($t)*) };
}

/// A firmware binary's entry point and SysTick handler: `decohere_embedded_cortex_m::firmware!(run);` with
/// `run: fn() -> decohere_core::Result<bool>`. Expanded in the binary itself, so the handler (which counts the
/// instruction clock's wraps) is part of the binary and no linker can leave it out.
#[macro_export]
macro_rules! firmware {
    ($run:path) => {
        #[cortex_m_rt::entry]
        fn main() -> ! {
            $crate::run_firmware($run)
        }

        #[cortex_m_rt::exception]
        fn SysTick() {
            $crate::clock::wrapped();
        }
    };
}

/// A firmware's whole life, called from each binary's entry ([`firmware!`]): paints the stack, starts the instruction
/// clock, runs `run`, prints an error by its variant name, and [`finish`]es with the verdict.
pub fn run_firmware(run: impl FnOnce() -> decohere_core::Result<bool>) -> ! {
    stack::paint_stack();
    let ok = clock::take_and_start()
        && match run() {
            Ok(ok) => ok,
            Err(e) => {
                say!("ERROR {}", report::error_name(&e));
                false
            }
        };
    finish(ok)
}

/// Ends a firmware: the whole run's deepest stack use, the RAM it needed with static data, the verdict, and
/// semihosting's exit status (0 when `ok` and within [`stack::RAM_BUDGET`]), which QEMU returns. The device
/// checks its own RAM budget, so a run whose log nobody reads (the STM32F4 build under QEMU, whose RTT
/// channel needs a probe) still fails by its exit status when over.
pub fn finish(ok: bool) -> ! {
    let painted = stack::painted_bytes();
    let peak = stack::record_peak(stack::peak_stack());
    let ram = stack::static_bytes() + peak;
    say!("STACK peak={} painted={} ram={} budget={}", peak, painted, ram, stack::RAM_BUDGET);
    let ok = ok && ram <= stack::RAM_BUDGET;
    say!("RESULT {}", if ok { "ok" } else { "fail" });
    use cortex_m_semihosting::debug;
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    #[allow(clippy::empty_loop)]
    loop {}
}

/// A panic says where (`PANIC file:line`, which the host test fails on) and exits QEMU with a failure status.
/// Its message is not formatted: that would link core's formatting of every panic payload (the core never
/// panics on caller input, so a panic here is a bug to reproduce on the host, where the message is printed),
/// and with defmt a formatted semihosting print would corrupt the frame stream.
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    match info.location() {
        Some(at) => say!("PANIC {}:{}", at.file(), at.line()),
        None => say!("PANIC"),
    }
    cortex_m_semihosting::debug::exit(cortex_m_semihosting::debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}
