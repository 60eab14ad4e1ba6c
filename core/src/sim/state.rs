//! The one trait both representations implement, so a circuit runs on a statevector or a density matrix.

use crate::error::{Error, Result};
use crate::sim::complex::{Mat2, C};
use crate::sim::gate::Gate;
use crate::sim::pauli::PauliString;
use crate::Real;

/// Number of qubits of a `D`-dimensional register; a compile-time error unless `D` is a power of two ≥ 2.
pub const fn qubits_of(d: usize) -> usize {
    assert!(d.is_power_of_two() && d >= 2, "the dimension D must be 2^n with n >= 1");
    d.trailing_zeros() as usize
}

/// A quantum register of `n` qubits (qubit 0 the most significant bit of a basis index) that gates act on.
///
/// The `*_raw` kernels trust their qubit arguments (circuits validate theirs once, when built); the checked
/// [`QuantumState::apply`] is for callers that pass qubits directly.
pub trait QuantumState<T: Real> {
    /// Number of qubits.
    fn qubits(&self) -> usize;
    /// Resets to |0…0⟩.
    fn reset(&mut self);
    /// A single-qubit gate by its matrix. `q < n`.
    fn single_raw(&mut self, q: usize, m: &Mat2<T>);
    /// A diagonal single-qubit gate diag(d0, d1), as phases. `q < n`.
    fn diagonal_raw(&mut self, q: usize, d0: C<T>, d1: C<T>);
    /// diag(1, 1, 1, phase) on qubits `a ≠ b` (CZ is phase −1).
    fn controlled_phase_raw(&mut self, a: usize, b: usize, phase: C<T>);
    /// CNOT with control `c ≠ t`.
    fn cnot_raw(&mut self, c: usize, t: usize);
    /// `⟨P⟩`, the real expectation of a Pauli string on qubits below `n`.
    fn expectation_raw(&self, p: &PauliString) -> T;
    /// Probability of each computational basis state (index with qubit 0 as the most significant bit).
    fn probabilities_raw(&self, out: &mut [T]);
    /// Probability that qubit `q` reads 1.
    fn probability_one_raw(&self, q: usize) -> T;

    /// Applies a resolved gate; `qubits[1]` is ignored by single-qubit gates. Unchecked.
    #[inline]
    fn gate_raw(&mut self, gate: &Gate<T>, qubits: [usize; 2]) {
        match gate {
            Gate::Single(m) => self.single_raw(qubits[0], m),
            Gate::Diagonal(a, b) => self.diagonal_raw(qubits[0], *a, *b),
            Gate::Cz => self.controlled_phase_raw(qubits[0], qubits[1], C::new(-T::one(), T::zero())),
            Gate::CPhase(p) => self.controlled_phase_raw(qubits[0], qubits[1], *p),
            Gate::Cnot => self.cnot_raw(qubits[0], qubits[1]),
        }
    }

    /// Applies a gate after checking its qubits.
    fn apply(&mut self, gate: &Gate<T>, qubits: &[usize]) -> Result<()> {
        let arity = match gate {
            Gate::Single(_) | Gate::Diagonal(..) => 1,
            _ => 2,
        };
        let q = check_qubits(qubits, arity, self.qubits())?;
        self.gate_raw(gate, q);
        Ok(())
    }

    /// `⟨P⟩` after checking that `P` fits in the register.
    fn expectation(&self, p: &PauliString) -> Result<T> {
        if p.min_qubits() > self.qubits() {
            return Err(Error::QubitOutOfRange { qubit: p.min_qubits() - 1, qubits: self.qubits() });
        }
        Ok(self.expectation_raw(p))
    }

    /// Writes the 2^n basis-state probabilities into `out`.
    fn probabilities(&self, out: &mut [T]) -> Result<()> {
        let d = 1usize << self.qubits();
        if out.len() != d {
            return Err(Error::LengthMismatch { got: out.len(), expected: d });
        }
        self.probabilities_raw(out);
        Ok(())
    }
}

/// Checks a gate's qubit list: the right count, each below `n`, distinct.
pub fn check_qubits(qubits: &[usize], arity: usize, n: usize) -> Result<[usize; 2]> {
    if qubits.len() != arity {
        return Err(Error::LengthMismatch { got: qubits.len(), expected: arity });
    }
    for &q in qubits {
        if q >= n {
            return Err(Error::QubitOutOfRange { qubit: q, qubits: n });
        }
    }
    if arity == 2 && qubits[0] == qubits[1] {
        return Err(Error::RepeatedQubit { qubit: qubits[0] });
    }
    Ok([qubits[0], if arity == 2 { qubits[1] } else { qubits[0] }])
}

/// The basis-index bit of qubit `q` in an `n`-qubit register.
#[inline(always)]
pub(crate) fn bit(n: usize, q: usize) -> usize {
    1usize << (n - 1 - q)
}

/// The sign `(-1)^{popcount(j & zmask)}` and phase `i^{#Y}` of `P|j⟩ = c(j)|j ⊕ xmask⟩`, as a factor.
#[inline(always)]
pub(crate) fn pauli_phase<T: Real>(j: usize, zmask: usize, base: (T, T)) -> (T, T) {
    if (j & zmask).count_ones() & 1 == 1 {
        (-base.0, -base.1)
    } else {
        base
    }
}
