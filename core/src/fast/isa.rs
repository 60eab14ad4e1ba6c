//! Which vector instructions the compiled engines' kernels run with, chosen at run time.
//!
//! The default x86-64 build targets SSE2 only, so that one binary runs on every x86-64 CPU. The batched
//! statevector kernels (a DQN update's samples side by side) are therefore compiled three times — for the
//! build's baseline, for AVX2 and for AVX-512F — and [`vectorized`] picks one per call from [`selected`],
//! which detects the CPU once (CPUID and XGETBV: the instructions must exist *and* the OS must save the wider
//! registers). A noiseless f64 DQN update gains 1.2–1.3× on AVX2 (`cargo bench -p decohere-core --bench isa`).
//!
//! The Pauli-basis kernels are not dispatched: their AVX2 copies gained at most 6 % on the noisy f64 update
//! and the extra copies slowed the baseline path by 15–25 % (f32 too), so they stay single (measured with
//! the same benchmark; see the note in `fast/pauli.rs`'s kernels).
//!
//! Every path gives the same bits. The kernels are written as lane-wise additions and multiplications in a
//! fixed order ([`super::lanes`]); wider registers only change how many lanes one instruction holds, and
//! Rust never contracts `a * b + c` into a fused multiply-add (only `mul_add` would, and the kernels have
//! none), so even the AVX-512 path, whose target feature implies FMA, rounds exactly as SSE2 does.
//! `core/tests/isa_paths.rs` runs every path this CPU has and compares the bits.
//!
//! On other architectures there is one path, [`Isa::Baseline`] (NEON on aarch64, where it is always
//! present; the Cortex-M4F's FPU), and the kernels are compiled once.

use crate::error::{Error, Result};

/// A set of vector instructions a kernel can be compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Isa {
    /// What the build targets (SSE2 on default x86-64 builds).
    Baseline,
    /// x86-64 with AVX2: 256-bit registers.
    Avx2,
    /// x86-64 with AVX-512F: 512-bit registers.
    Avx512,
}

impl Isa {
    /// Every path, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Baseline, Isa::Avx2, Isa::Avx512];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// The path named `name` ([`Isa::name`]).
    pub fn from_name(name: &str) -> Option<Isa> {
        Isa::ALL.into_iter().find(|i| i.name() == name)
    }

    /// Whether this CPU (and OS) can run the path.
    pub fn supported(self) -> bool {
        self as u8 <= detect() as u8
    }
}

/// The widest path this CPU runs.
pub fn detect() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        x86::detect()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Isa::Baseline
    }
}

/// The path the kernels use: the one set by [`select`], else [`detect`]'s (detected on first use).
#[inline]
pub fn selected() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        x86::selected()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Isa::Baseline
    }
}

/// Makes the kernels use `isa` from now on, in every thread (results do not change: every path gives the
/// same bits; only speed does). Refused with [`Error::UnsupportedIsa`] when this CPU cannot run it.
pub fn select(isa: Isa) -> Result<()> {
    if !isa.supported() {
        return Err(Error::UnsupportedIsa { isa: isa.name(), best: detect().name() });
    }
    #[cfg(target_arch = "x86_64")]
    x86::store(isa);
    Ok(())
}

/// Runs `f` compiled for the [`selected`] path when the kernel's values `V` (one amplitude of every lane) are
/// at least 128 bits wide: a batch's lanes. One sample's values (a single f64 or f32) run the baseline copy
/// alone (the test is on a constant, so the other arms vanish): their AVX copies measured slower
/// (`decohere bench`, one noiseless forward: 0.77–0.86×). Callers pass an `#[inline(always)]` closure holding
/// the kernel's loops: it is inlined into each arm, so each arm is a copy of the loops vectorized for its
/// path (the AVX arms inside functions that carry the path's target features).
#[inline(always)]
pub(crate) fn vectorized<V, R>(f: impl FnOnce() -> R) -> R {
    if core::mem::size_of::<V>() < 16 {
        return f();
    }
    match selected() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `selected` only returns a path this CPU supports (`detect` and `select` check).
        Isa::Avx2 => unsafe { x86::avx2(f) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        Isa::Avx512 => unsafe { x86::avx512(f) },
        _ => f(),
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use super::Isa;
    use core::arch::x86_64::{__cpuid_count, _xgetbv, CpuidResult};
    use core::sync::atomic::{AtomicU8, Ordering};

    /// The selected path as `Isa as u8`, or [`UNSET`] before the first use.
    static SELECTED: AtomicU8 = AtomicU8::new(UNSET);
    const UNSET: u8 = u8::MAX;

    #[inline]
    pub(crate) fn selected() -> Isa {
        match SELECTED.load(Ordering::Relaxed) {
            0 => Isa::Baseline,
            1 => Isa::Avx2,
            2 => Isa::Avx512,
            _ => {
                let isa = detect();
                // A race with `select` is harmless: every path gives the same bits.
                let _ = SELECTED.compare_exchange(UNSET, isa as u8, Ordering::Relaxed, Ordering::Relaxed);
                isa
            }
        }
    }

    pub(crate) fn store(isa: Isa) {
        SELECTED.store(isa as u8, Ordering::Relaxed);
    }

    fn cpuid(leaf: u32) -> CpuidResult {
        // CPUID exists on every x86-64 CPU (`__cpuid_count` is an unsafe fn on older toolchains).
        #[allow(unused_unsafe)]
        // SAFETY: CPUID is part of the x86-64 baseline.
        unsafe {
            __cpuid_count(leaf, 0)
        }
    }

    /// XCR0: which register states the OS saves on a context switch.
    #[target_feature(enable = "xsave")]
    unsafe fn xcr0() -> u64 {
        _xgetbv(0)
    }

    /// The widest path the CPU has and the OS enables (the check `std`'s feature detection makes).
    pub(crate) fn detect() -> Isa {
        let max_leaf = cpuid(0).eax;
        let l1 = cpuid(1);
        let (osxsave, avx) = (l1.ecx & (1 << 27) != 0, l1.ecx & (1 << 28) != 0);
        if max_leaf < 7 || !osxsave || !avx {
            return Isa::Baseline;
        }
        // SAFETY: OSXSAVE set means XGETBV is available and enabled.
        let xcr0 = unsafe { xcr0() };
        // SSE and AVX state (bits 1, 2); AVX-512 adds opmask and both halves of the upper registers (5–7).
        let (ymm, zmm) = (xcr0 & 0b110 == 0b110, xcr0 & 0b1110_0110 == 0b1110_0110);
        let l7 = cpuid(7);
        let (avx2, avx512f) = (l7.ebx & (1 << 5) != 0, l7.ebx & (1 << 16) != 0);
        if ymm && zmm && avx2 && avx512f {
            Isa::Avx512
        } else if ymm && avx2 {
            Isa::Avx2
        } else {
            Isa::Baseline
        }
    }

    /// `f` compiled with AVX2. Safety: the CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
        f()
    }

    /// `f` compiled with AVX-512F. Safety: the CPU must support AVX-512F.
    #[target_feature(enable = "avx512f")]
    #[inline]
    pub(crate) unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
        f()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_the_baseline_is_always_there() {
        for isa in Isa::ALL {
            assert_eq!(Isa::from_name(isa.name()), Some(isa));
        }
        assert_eq!(Isa::from_name("sse2"), None);
        assert!(Isa::Baseline.supported());
        assert!(detect().supported());
    }

    #[test]
    fn an_unsupported_path_is_refused_in_one_line() {
        let best = detect();
        if let Some(&wider) = Isa::ALL.iter().find(|i| !i.supported()) {
            let e = select(wider).unwrap_err();
            assert_eq!(e, Error::UnsupportedIsa { isa: wider.name(), best: best.name() });
            let mut buf = [0u8; 160];
            let line = crate::error::display(&mut buf, &e);
            assert!(line.contains(wider.name()) && line.contains(best.name()), "{line}");
        }
        // The selection is unchanged by a refusal (this test does not change it otherwise: other tests run
        // beside it in this process).
        assert!(selected().supported());
    }
}
