//! The data re-uploading circuit of seed 003 and the TensorFlow Quantum RL tutorial, with Cirq's moment
//! structure so that a noise level `p` means what it meant there.

use crate::error::{Error, Result};
use crate::sim::circuit::{Angle, Circuit};
use crate::sim::encoding::Encoding;
use crate::sim::gate::GateKind;
use crate::Real;

/// Shape of a re-uploading circuit: `layers` blocks of `[RX][RY][RZ]`, a CZ ring, `[RX(enc(λ·s))]`; then a
/// final `[RX][RY][RZ]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Reupload {
    /// Number of qubits `n` (= observation length).
    pub qubits: usize,
    /// Number of re-uploading layers `L`.
    pub layers: usize,
    /// The input squashing function.
    pub encoding: Encoding,
}

impl Reupload {
    /// Number of input-scaling parameters λ: `L·n`. They come first in the parameter vector.
    pub fn lambda_len(&self) -> usize {
        self.layers * self.qubits
    }
    /// Number of rotation angles θ: `(L+1)·n·3`, after the λ.
    pub fn theta_len(&self) -> usize {
        (self.layers + 1) * self.qubits * 3
    }
    /// All circuit parameters: λ then θ.
    pub fn param_len(&self) -> usize {
        self.lambda_len() + self.theta_len()
    }
    /// Index of λ for layer `l`, qubit `q`.
    pub fn lambda_index(&self, l: usize, q: usize) -> usize {
        l * self.qubits + q
    }
    /// Index of θ for layer `l` (0..=L), qubit `q`, rotation `k` (0 = RX, 1 = RY, 2 = RZ).
    pub fn theta_index(&self, l: usize, q: usize, k: usize) -> usize {
        self.lambda_len() + (l * self.qubits + q) * 3 + k
    }
    /// Moments of the circuit, `L·(n+4)+3` for n ≥ 3 (43 for n = 4, L = 5), `L·5+3` for n = 2, `L·4+3` for n = 1.
    pub fn moment_count(&self) -> usize {
        self.layers * (self.ring_moments() + 4) + 3
    }
    /// Number of gates.
    pub fn gate_count(&self) -> usize {
        self.layers * (4 * self.qubits + self.ring_len()) + 3 * self.qubits
    }
    fn ring_len(&self) -> usize {
        match self.qubits {
            1 => 0,
            2 => 1,
            n => n,
        }
    }
    fn ring_moments(&self) -> usize {
        self.ring_len()
    }

    /// Builds the circuit. Fails if it does not fit `CAP` gates or 16 qubits.
    pub fn build<T: Real, const CAP: usize>(&self) -> Result<Circuit<T, CAP>> {
        if self.layers == 0 {
            return Err(Error::ZeroCount);
        }
        if self.gate_count() > CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        let n = self.qubits;
        let mut c = Circuit::new(n)?;
        let rot = |c: &mut Circuit<T, CAP>, l: usize| -> Result<()> {
            for (k, kind) in [GateKind::Rx, GateKind::Ry, GateKind::Rz].into_iter().enumerate() {
                c.new_moment();
                for q in 0..n {
                    c.append(kind, &[q], Angle::Param(self.theta_index(l, q, k) as u16))?;
                }
            }
            Ok(())
        };
        for l in 0..self.layers {
            rot(&mut c, l)?;
            // The ring as appended ops (EARLIEST): CZ(0,1), CZ(1,2), …, then CZ(0,n−1); each lands in its own moment.
            c.new_moment();
            for q in 0..n.saturating_sub(1) {
                c.append(GateKind::Cz, &[q, q + 1], Angle::Fixed(T::zero()))?;
            }
            if n > 2 {
                c.append(GateKind::Cz, &[0, n - 1], Angle::Fixed(T::zero()))?;
            }
            c.new_moment();
            for q in 0..n {
                let angle =
                    Angle::Encoded { input: q as u16, scale: self.lambda_index(l, q) as u16, encoding: self.encoding };
                c.append(GateKind::Rx, &[q], angle)?;
            }
        }
        rot(&mut c, self.layers)?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moment_structure_matches_cirq() {
        for (n, l, moments) in [(4, 5, 43), (2, 3, 18), (3, 2, 17), (8, 5, 63)] {
            let r = Reupload { qubits: n, layers: l, encoding: Encoding::Tanh };
            let c: Circuit<f64, 512> = r.build().unwrap();
            assert_eq!(c.moments(), moments, "n={n} L={l}");
            assert_eq!(r.moment_count(), moments);
            assert_eq!(c.ops().len(), r.gate_count());
            assert_eq!(c.param_len(), r.param_len());
            assert_eq!(c.input_len(), n);
        }
    }

    #[test]
    fn too_small_capacity_is_an_error() {
        let r = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
        assert_eq!(r.build::<f64, 16>().unwrap_err(), Error::CapacityExceeded { capacity: 16 });
    }
}
