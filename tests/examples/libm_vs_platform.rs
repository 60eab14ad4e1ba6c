//! How often the platform's C library and the libm crate (what `decohere_core::Real` calls) disagree in the
//! last bit, per function: why results computed through the platform's maths were not reproducible across
//! machines, and why the switch to libm changed training results (see `core/src/sim/real.rs`).
//!
//! `cargo run --release -p decohere-tests --example libm_vs_platform` (Linux: the C library is glibc).

use std::ffi::{c_double, c_float};

extern "C" {
    fn pow(x: c_double, y: c_double) -> c_double;
    fn sin(x: c_double) -> c_double;
    fn cos(x: c_double) -> c_double;
    fn tanh(x: c_double) -> c_double;
    fn atan(x: c_double) -> c_double;
    fn exp(x: c_double) -> c_double;
    fn log(x: c_double) -> c_double;
    fn tanhf(x: c_float) -> c_float;
    fn sinf(x: c_float) -> c_float;
}

fn main() {
    // xorshift64: uniform arguments, the same on every run.
    let mut s: u64 = 0x1234_5678;
    let mut uniform = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let n = 1_000_000;
    type Pair = (&'static str, fn(f64) -> bool);
    let checks: [Pair; 9] = [
        ("pow(x, 2), x in [-10, 10]", |x| unsafe { pow(x, 2.0) } != libm::pow(x, 2.0)),
        ("sin, x in [-10, 10]", |x| unsafe { sin(x) } != libm::sin(x)),
        ("cos, x in [-10, 10]", |x| unsafe { cos(x) } != libm::cos(x)),
        ("tanh, x in [-2, 2]", |x| unsafe { tanh(x / 5.0) } != libm::tanh(x / 5.0)),
        ("atan, x in [-10, 10]", |x| unsafe { atan(x) } != libm::atan(x)),
        ("exp, x in [-10, 10]", |x| unsafe { exp(x) } != libm::exp(x)),
        ("log, x in [0, 10]", |x| unsafe { log(x.abs()) } != libm::log(x.abs())),
        ("tanhf, x in [-2, 2]", |x| unsafe { tanhf((x / 5.0) as f32) } != libm::tanhf((x / 5.0) as f32)),
        ("sinf, x in [-10, 10]", |x| unsafe { sinf(x as f32) } != libm::sinf(x as f32)),
    ];
    let mut differ = [0usize; 9];
    for _ in 0..n {
        let x = (uniform() - 0.5) * 20.0;
        for (d, (_, check)) in differ.iter_mut().zip(&checks) {
            *d += usize::from(check(x));
        }
    }
    println!("last-bit disagreements between the C library and the libm crate, {n} arguments each:");
    for ((name, _), d) in checks.iter().zip(differ) {
        println!("  {name}: {d} ({:.2} %)", 100.0 * d as f64 / n as f64);
    }
}
