//! Pauli strings such as `Z0Z1` or `X0Y2`: the observables whose expectations are the circuit's outputs.

use crate::error::{Error, Result};

/// The most qubits a Pauli string (and a trajectory record) can name: masks are `u32`.
pub const MAX_PAULI_QUBITS: usize = 32;
/// The most observables one evaluation measures (a model's outputs read from a circuit).
pub const MAX_OBSERVABLES: usize = 16;

/// A tensor product of X, Y and Z on distinct qubits; identity elsewhere. Bit `q` of `x` / `z` is set where
/// qubit `q` carries X (x only), Z (z only) or Y (both).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PauliString {
    /// Qubits with an X or Y factor.
    pub x: u32,
    /// Qubits with a Z or Y factor.
    pub z: u32,
}

impl PauliString {
    /// The identity.
    pub const IDENTITY: PauliString = PauliString { x: 0, z: 0 };

    /// Z on one qubit.
    pub const fn z(qubit: usize) -> Self {
        PauliString { x: 0, z: 1 << qubit }
    }

    /// Z on every qubit in `qubits`.
    pub fn z_product(qubits: &[usize]) -> Result<Self> {
        let mut z = 0u32;
        for &q in qubits {
            if q >= MAX_PAULI_QUBITS {
                return Err(Error::TooManyQubits { qubits: q + 1, max: MAX_PAULI_QUBITS });
            }
            z |= 1 << q;
        }
        Ok(PauliString { x: 0, z })
    }

    /// Parses `"Z0Z1"`, `"X0 Y2"`, `"I"` (identity); letters in either case, any qubit order, each qubit once.
    pub fn parse(s: &str) -> Result<Self> {
        let b = s.as_bytes();
        let mut i = 0;
        let mut out = PauliString::IDENTITY;
        let mut any = false;
        while i < b.len() {
            let letter = b[i].to_ascii_uppercase();
            i += 1;
            match letter {
                b' ' | b'*' | b'_' => continue,
                b'I' if b.len() == 1 => return Ok(PauliString::IDENTITY),
                b'X' | b'Y' | b'Z' => {}
                _ => return Err(Error::InvalidPauliString),
            }
            let start = i;
            let mut q: usize = 0;
            while i < b.len() && b[i].is_ascii_digit() {
                q = q.saturating_mul(10).saturating_add((b[i] - b'0') as usize);
                i += 1;
            }
            if i == start {
                return Err(Error::InvalidPauliString);
            }
            if q >= MAX_PAULI_QUBITS {
                return Err(Error::TooManyQubits { qubits: q.saturating_add(1), max: MAX_PAULI_QUBITS });
            }
            let bit = 1u32 << q;
            if (out.x | out.z) & bit != 0 {
                return Err(Error::InvalidPauliString);
            }
            match letter {
                b'X' => out.x |= bit,
                b'Y' => {
                    out.x |= bit;
                    out.z |= bit
                }
                _ => out.z |= bit,
            }
            any = true;
        }
        if any {
            Ok(out)
        } else {
            Err(Error::InvalidPauliString)
        }
    }

    /// The highest qubit index named plus one (0 for the identity).
    pub fn min_qubits(&self) -> usize {
        (32 - (self.x | self.z).leading_zeros()) as usize
    }

    /// The factor on qubit `q`: 0 = I, 1 = X, 2 = Y, 3 = Z.
    pub fn factor(&self, q: usize) -> u8 {
        let x = (self.x >> q) & 1;
        let z = (self.z >> q) & 1;
        match (x, z) {
            (0, 0) => 0,
            (1, 0) => 1,
            (1, 1) => 2,
            _ => 3,
        }
    }

    /// Number of Y factors (each contributes a factor i).
    pub fn y_count(&self) -> u32 {
        (self.x & self.z).count_ones()
    }

    /// Masks over basis-index bits for an `n`-qubit register (qubit 0 = most significant bit).
    pub fn basis_masks(&self, n: usize) -> (usize, usize) {
        let mut xm = 0usize;
        let mut zm = 0usize;
        for q in 0..n {
            let bit = 1usize << (n - 1 - q);
            if (self.x >> q) & 1 == 1 {
                xm |= bit;
            }
            if (self.z >> q) & 1 == 1 {
                zm |= bit;
            }
        }
        (xm, zm)
    }

    /// Writes the string in the parse format (`Z0Z1`) into `out`, returning the used prefix.
    pub fn write_to<'a>(&self, out: &'a mut [u8; 3 * MAX_PAULI_QUBITS]) -> &'a str {
        let mut n = 0;
        for q in 0..MAX_PAULI_QUBITS {
            let l = match self.factor(q) {
                1 => b'X',
                2 => b'Y',
                3 => b'Z',
                _ => continue,
            };
            out[n] = l;
            n += 1;
            if q >= 10 {
                out[n] = b'0' + (q / 10) as u8;
                n += 1;
            }
            out[n] = b'0' + (q % 10) as u8;
            n += 1;
        }
        if n == 0 {
            out[0] = b'I';
            n = 1;
        }
        core::str::from_utf8(&out[..n]).unwrap_or("I")
    }
}

impl core::fmt::Display for PauliString {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let mut buf = [0u8; 3 * MAX_PAULI_QUBITS];
        f.write_str(self.write_to(&mut buf))
    }
}

/// The phase factor `i^{#Y}` as (re, im) components in {−1, 0, 1}.
pub(crate) fn i_power(k: u32) -> (i8, i8) {
    match k % 4 {
        0 => (1, 0),
        1 => (0, 1),
        2 => (-1, 0),
        _ => (0, -1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints() {
        let p = PauliString::parse("Z0Z1").unwrap();
        assert_eq!(p, PauliString { x: 0, z: 3 });
        let q = PauliString::parse("x0 y2 z11").unwrap();
        assert_eq!(q.factor(0), 1);
        assert_eq!(q.factor(2), 2);
        assert_eq!(q.factor(11), 3);
        let mut buf = [0u8; 96];
        assert_eq!(q.write_to(&mut buf), "X0Y2Z11");
        assert_eq!(PauliString::parse("I").unwrap(), PauliString::IDENTITY);
        assert_eq!(q.min_qubits(), 12);
    }

    #[test]
    fn rejects_bad_strings() {
        for s in ["", "Z", "Q0", "Z0Z0", "Z99", "0Z", "ZZ1"] {
            assert!(PauliString::parse(s).is_err(), "{s}");
        }
    }

    #[test]
    fn basis_masks_are_msb_first() {
        let p = PauliString::parse("X0Z2").unwrap();
        assert_eq!(p.basis_masks(3), (0b100, 0b001));
    }
}
