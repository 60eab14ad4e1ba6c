//! Exact floats and error names in a few hundred bytes of flash.

/// An f32 printed as 9 significant decimal digits and its exact bits: `0.289285868 (3e941d3b)`.
///
/// core's float formatting (Grisu with a Dragon4 fallback) costs ~13 KiB of flash; this costs a few hundred
/// bytes. The decimal is for people (the last digit may be off by one: it is scaled in f64); the bits are what
/// the host test reads.
pub struct F(pub f32);

#[cfg(not(defmt_log))]
impl core::fmt::Display for F {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let x = self.0;
        let bits = x.to_bits();
        if x.is_nan() {
            return write!(f, "nan ({:08x})", bits);
        }
        if x.is_sign_negative() {
            f.write_str("-")?;
        }
        if x.is_infinite() {
            return write!(f, "inf ({:08x})", bits);
        }
        let mut m = (x as f64).abs();
        let mut e = 0i32;
        if m != 0.0 {
            while m >= 10.0 {
                m /= 10.0;
                e += 1;
            }
            while m < 1.0 {
                m *= 10.0;
                e -= 1;
            }
        }
        // Nine digits d0.d1…d8 × 10^e: enough to tell any two f32 apart.
        let mut digits = (m * 1e8 + 0.5) as u32;
        if digits >= 1_000_000_000 {
            digits /= 10;
            e += 1;
        }
        let mut d = [0u8; 9];
        for i in (0..9).rev() {
            d[i] = b'0' + (digits % 10) as u8;
            digits /= 10;
        }
        fn text(b: &[u8]) -> &str {
            core::str::from_utf8(b).unwrap_or("?")
        }
        if (-4..9).contains(&e) {
            if e >= 0 {
                let int = e as usize + 1;
                f.write_str(text(&d[..int]))?;
                f.write_str(".")?;
                f.write_str(text(&d[int..]))?;
                if int == 9 {
                    f.write_str("0")?;
                }
            } else {
                f.write_str("0.")?;
                for _ in 0..(-e - 1) {
                    f.write_str("0")?;
                }
                f.write_str(text(&d))?;
            }
        } else {
            write!(f, "{}.{}e{}", text(&d[..1]), text(&d[1..]), e)?;
        }
        write!(f, " ({:08x})", bits)
    }
}

/// With defmt the host formats the float (`defmt-print` uses Rust's shortest round-trip decimal), so the
/// device sends only its 4 bytes and the bits.
#[cfg(defmt_log)]
impl defmt::Format for F {
    fn format(&self, f: defmt::Formatter<'_>) {
        defmt::write!(f, "{=f32} ({=u32:08x})", self.0, self.0.to_bits())
    }
}

/// The error's variant, without core's Display/Debug (they format f64 fields and pull in float printing).
pub fn error_name(e: &decohere_core::Error) -> &'static str {
    use decohere_core::Error::*;
    match e {
        ProbabilityOutOfRange { .. } => "ProbabilityOutOfRange",
        QubitOutOfRange { .. } => "QubitOutOfRange",
        CapacityExceeded { .. } => "CapacityExceeded",
        LengthMismatch { .. } => "LengthMismatch",
        IndexOutOfRange { .. } => "IndexOutOfRange",
        NonFinite => "NonFinite",
        InvalidPauliString => "InvalidPauliString",
        NotEnoughSamples { .. } => "NotEnoughSamples",
        ZeroCount => "ZeroCount",
        Env(_) => "Env",
        _ => "other",
    }
}
