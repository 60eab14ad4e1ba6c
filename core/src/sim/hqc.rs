//! Seed 002's hybrid circuit (HQC): re-uploading layers of an `RX(λ·s)` encoding, a parameterised CZ on every
//! pair of qubits and `RX RY RZ` rotations, with Cirq's moment structure so that per-moment noise means what a
//! Cirq (or TensorFlow Quantum) build of it would.

use crate::error::{Error, Result};
use crate::sim::circuit::{Angle, Circuit};
use crate::sim::encoding::Encoding;
use crate::sim::gate::GateKind;
use crate::Real;

/// Shape of seed 002's hybrid circuit: `layers` blocks of
///
/// 1. `[RX(λ·s_q)]` on every qubit (identity encoding; one λ per qubit and layer),
/// 2. `CPhase(φ)` = diag(1, 1, 1, e^{iφ}) = `cirq.CZPowGate(exponent=φ/π)` on every pair `(i, j)`, `i < j`, in
///    the order (0,1), (0,2), …, (0,n−1), (1,2), …, (n−2,n−1),
/// 3. `[RX(θ)][RY(θ)][RZ(θ)]` on every qubit,
///
/// and no final rotation layer. For 4 qubits and 7 layers: 28 λ + 42 φ + 84 θ = 154 parameters (seed 002).
///
/// Moments are those of a Cirq program that adds each block as its own `cirq.Circuit` (as the TensorFlow
/// Quantum tutorial does): the encoding is one moment, the rotations three, and the pairs are placed by Cirq's
/// `InsertStrategy.EARLIEST` in their order — for 4 qubits five moments `{(0,1)}`, `{(0,2)}`, `{(0,3),(1,2)}`,
/// `{(1,3)}`, `{(2,3)}`. That is `L·(1 + pair moments + 3)` moments, 63 for 4 qubits and 7 layers; per-moment
/// noise acts after each of them on every qubit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Hqc {
    /// Number of qubits `n` (= observation length).
    pub qubits: usize,
    /// Number of layers `L`.
    pub layers: usize,
}

impl Hqc {
    /// Seed 002's circuit: 4 qubits, 7 layers.
    pub const SEED_002: Hqc = Hqc { qubits: 4, layers: 7 };

    /// Number of qubit pairs `n(n−1)/2`.
    pub fn pair_count(&self) -> usize {
        self.qubits * self.qubits.saturating_sub(1) / 2
    }
    /// Number of input-scaling parameters λ: `L·n`. They come first in the parameter vector.
    pub fn lambda_len(&self) -> usize {
        self.layers * self.qubits
    }
    /// Number of entangling angles φ: `L·n(n−1)/2`, after the λ.
    pub fn phi_len(&self) -> usize {
        self.layers * self.pair_count()
    }
    /// Number of rotation angles θ: `L·n·3`, after the φ.
    pub fn theta_len(&self) -> usize {
        self.layers * self.qubits * 3
    }
    /// All circuit parameters: λ, φ, θ.
    pub fn param_len(&self) -> usize {
        self.lambda_len() + self.phi_len() + self.theta_len()
    }
    /// Index of λ for layer `l`, qubit `q`.
    pub fn lambda_index(&self, l: usize, q: usize) -> usize {
        l * self.qubits + q
    }
    /// Index of φ for layer `l` and the `k`-th pair in the order (0,1), (0,2), …, (n−2,n−1).
    pub fn phi_index(&self, l: usize, k: usize) -> usize {
        self.lambda_len() + l * self.pair_count() + k
    }
    /// Index of θ for layer `l`, qubit `q`, rotation `k` (0 = RX, 1 = RY, 2 = RZ).
    pub fn theta_index(&self, l: usize, q: usize, k: usize) -> usize {
        self.lambda_len() + self.phi_len() + (l * self.qubits + q) * 3 + k
    }
    /// Number of gates: `L·(4n + n(n−1)/2)`.
    pub fn gate_count(&self) -> usize {
        self.layers * (4 * self.qubits + self.pair_count())
    }
    /// Moments of the circuit: `L·(4 + m)` where `m` is the number of moments EARLIEST packs the pairs into
    /// (1 for 2 qubits, 3 for 3, 5 for 4).
    pub fn moment_count(&self) -> usize {
        self.layers * (4 + self.pair_moments())
    }
    /// Moments of one all-to-all block as Cirq's EARLIEST strategy places the pairs in order.
    fn pair_moments(&self) -> usize {
        let mut next_free = [0usize; crate::sim::circuit::MAX_QUBITS];
        let mut moments = 0;
        for (a, b) in Pairs::new(self.qubits.min(crate::sim::circuit::MAX_QUBITS)) {
            let m = next_free[a].max(next_free[b]);
            next_free[a] = m + 1;
            next_free[b] = m + 1;
            moments = moments.max(m + 1);
        }
        moments
    }

    /// Builds the circuit. Fails on zero layers, fewer than 2 qubits (no pairs to entangle), more than 16 qubits
    /// or more gates than `CAP`.
    pub fn build<T: Real, const CAP: usize>(&self) -> Result<Circuit<T, CAP>> {
        if self.layers == 0 {
            return Err(Error::ZeroCount);
        }
        if self.qubits < 2 {
            return Err(Error::LengthMismatch { got: self.qubits, expected: 2 });
        }
        let mut c = Circuit::new(self.qubits)?;
        if self.gate_count() > CAP {
            return Err(Error::CapacityExceeded { capacity: CAP });
        }
        let n = self.qubits;
        for l in 0..self.layers {
            c.new_moment();
            for q in 0..n {
                let angle = Angle::Encoded {
                    input: q as u16,
                    scale: self.lambda_index(l, q) as u16,
                    encoding: Encoding::Identity,
                };
                c.append(GateKind::Rx, &[q], angle)?;
            }
            // Appended in order without barriers between them: EARLIEST packs disjoint pairs together.
            c.new_moment();
            for (k, (a, b)) in Pairs::new(n).enumerate() {
                c.append(GateKind::CPhase, &[a, b], Angle::Param(self.phi_index(l, k) as u16))?;
            }
            for (k, kind) in [GateKind::Rx, GateKind::Ry, GateKind::Rz].into_iter().enumerate() {
                c.new_moment();
                for q in 0..n {
                    c.append(kind, &[q], Angle::Param(self.theta_index(l, q, k) as u16))?;
                }
            }
        }
        Ok(c)
    }
}

/// The pairs `(i, j)`, `i < j`, in lexicographic order.
struct Pairs {
    n: usize,
    i: usize,
    j: usize,
}

impl Pairs {
    fn new(n: usize) -> Self {
        Pairs { n, i: 0, j: 1 }
    }
}

impl Iterator for Pairs {
    type Item = (usize, usize);
    fn next(&mut self) -> Option<(usize, usize)> {
        if self.j >= self.n {
            return None;
        }
        let pair = (self.i, self.j);
        self.j += 1;
        if self.j >= self.n {
            self.i += 1;
            self.j = self.i + 1;
        }
        Some(pair)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_002_has_154_circuit_parameters() {
        let h = Hqc::SEED_002;
        assert_eq!((h.lambda_len(), h.phi_len(), h.theta_len()), (28, 42, 84));
        assert_eq!(h.param_len(), 154);
        let c: Circuit<f64, 256> = h.build().unwrap();
        assert_eq!(c.param_len(), 154);
        assert_eq!(c.input_len(), 4);
        assert_eq!(c.ops().len(), h.gate_count());
        assert_eq!(c.moments(), 63);
    }

    #[test]
    fn moments_follow_cirqs_earliest_strategy() {
        for (n, l, moments) in [(2, 3, 15), (3, 2, 14), (4, 7, 63), (5, 1, 4 + 7)] {
            let h = Hqc { qubits: n, layers: l };
            let c: Circuit<f64, 512> = h.build().unwrap();
            assert_eq!(c.moments(), moments, "n={n} L={l}");
            assert_eq!(h.moment_count(), moments);
        }
        // The 4-qubit block: {(0,1)}, {(0,2)}, {(0,3),(1,2)}, {(1,3)}, {(2,3)} after the encoding moment.
        let c: Circuit<f64, 64> = Hqc { qubits: 4, layers: 1 }.build().unwrap();
        let pairs = c.ops().iter().filter(|o| o.kind == GateKind::CPhase).map(|o| (o.moment, o.qubits));
        let expected = [(1, [0, 1]), (2, [0, 2]), (3, [0, 3]), (3, [1, 2]), (4, [1, 3]), (5, [2, 3])];
        assert!(pairs.eq(expected), "pairs and their moments");
    }

    #[test]
    fn bad_shapes_are_errors() {
        assert_eq!(Hqc { qubits: 4, layers: 0 }.build::<f64, 256>().unwrap_err(), Error::ZeroCount);
        assert!(Hqc { qubits: 1, layers: 2 }.build::<f64, 256>().is_err());
        assert_eq!(Hqc::SEED_002.build::<f64, 128>().unwrap_err(), Error::CapacityExceeded { capacity: 128 });
    }
}
