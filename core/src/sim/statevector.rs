//! Pure states: `StateVector<T, D>` with `D = 2^n` amplitudes, for noiseless runs and trajectories.

use crate::error::{Error, Result};
use crate::sim::amplitude_pairs;
use crate::sim::complex::{zero, Mat2, C};
use crate::sim::pauli::{i_power, PauliString};
use crate::sim::state::{bit, pauli_phase, qubits_of, QuantumState};
use crate::Real;

/// A pure state of `n = log2(D)` qubits; qubit 0 is the most significant bit of an amplitude's index.
#[derive(Clone, Debug, PartialEq)]
pub struct StateVector<T, const D: usize> {
    amps: [C<T>; D],
}

impl<T: Real, const D: usize> StateVector<T, D> {
    /// Number of qubits (a compile-time error unless `D` is a power of two).
    pub const QUBITS: usize = qubits_of(D);

    /// |0…0⟩.
    pub fn new() -> Self {
        let _ = Self::QUBITS;
        let mut amps = [zero(); D];
        amps[0] = C::new(T::one(), T::zero());
        StateVector { amps }
    }

    /// The basis state |index⟩.
    pub fn basis(index: usize) -> Result<Self> {
        if index >= D {
            return Err(Error::IndexOutOfRange { index, len: D });
        }
        let mut s = Self::new();
        s.amps[0] = zero();
        s.amps[index] = C::new(T::one(), T::zero());
        Ok(s)
    }

    /// A state from amplitudes whose squared norm is 1 within the scalar's tolerance.
    pub fn from_amplitudes(amps: [C<T>; D]) -> Result<Self> {
        let norm: T = amps.iter().fold(T::zero(), |acc, a| acc + a.norm_sqr());
        if !norm.is_finite() || (norm - T::one()).abs() > T::tolerance() {
            return Err(Error::NotNormalisable);
        }
        Ok(StateVector { amps })
    }

    /// A state from any non-zero finite amplitudes, normalised.
    pub fn normalised(mut amps: [C<T>; D]) -> Result<Self> {
        let norm: T = amps.iter().fold(T::zero(), |acc, a| acc + a.norm_sqr());
        if !norm.is_finite() || norm <= T::zero() {
            return Err(Error::NotNormalisable);
        }
        let s = T::one() / norm.sqrt();
        for a in amps.iter_mut() {
            *a = *a * s;
        }
        Ok(StateVector { amps })
    }

    /// The amplitudes.
    pub fn amplitudes(&self) -> &[C<T>; D] {
        &self.amps
    }

    /// `⟨self|other⟩`.
    pub fn inner(&self, other: &Self) -> C<T> {
        self.amps.iter().zip(other.amps.iter()).fold(zero(), |acc, (a, b)| acc + a.conj() * *b)
    }

    /// `⟨self| P |other⟩` for a Pauli string (an overlap, used by adjoint gradients).
    pub fn pauli_overlap(&self, p: &PauliString, other: &Self) -> C<T> {
        let (xm, zm) = p.basis_masks(Self::QUBITS);
        let (r, i) = i_power(p.y_count());
        let base = (T::of(r as f64), T::of(i as f64));
        let mut acc = zero();
        for j in 0..D {
            let (pr, pi) = pauli_phase(j, zm, base);
            // P|j⟩ = c(j)|j⊕x⟩, so ⟨a|P|b⟩ = Σ_j c(j) conj(a_{j⊕x}) b_j.
            acc = acc + self.amps[j ^ xm].conj() * other.amps[j] * C::new(pr, pi);
        }
        acc
    }

    /// Sets every amplitude to zero (an unnormalised vector: adjoint accumulators).
    pub(crate) fn clear(&mut self) {
        self.amps = [zero(); D];
    }

    /// `self ← self + other` (summing adjoints).
    pub(crate) fn add(&mut self, other: &Self) {
        for (a, b) in self.amps.iter_mut().zip(other.amps.iter()) {
            *a = *a + *b;
        }
    }

    /// Replaces `self` by `Σ_k w_k P_k |src⟩`: the adjoint seed of a weighted sum of observables.
    pub fn set_weighted_paulis(&mut self, src: &Self, paulis: &[PauliString], weights: &[T]) {
        self.amps = [zero(); D];
        for (p, &w) in paulis.iter().zip(weights) {
            if w == T::zero() {
                continue;
            }
            let (xm, zm) = p.basis_masks(Self::QUBITS);
            let (r, i) = i_power(p.y_count());
            let base = (T::of(r as f64), T::of(i as f64));
            for j in 0..D {
                let (pr, pi) = pauli_phase(j, zm, base);
                self.amps[j ^ xm] = self.amps[j ^ xm] + src.amps[j] * C::new(pr * w, pi * w);
            }
        }
    }
}

impl<T: Real, const D: usize> Default for StateVector<T, D> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const D: usize> QuantumState<T> for StateVector<T, D> {
    fn qubits(&self) -> usize {
        Self::QUBITS
    }

    fn reset(&mut self) {
        self.amps = [zero(); D];
        self.amps[0] = C::new(T::one(), T::zero());
    }

    #[inline]
    fn single_raw(&mut self, q: usize, m: &Mat2<T>) {
        amplitude_pairs::single(&mut self.amps, bit(Self::QUBITS, q), m);
    }

    #[inline]
    fn diagonal_raw(&mut self, q: usize, d0: C<T>, d1: C<T>) {
        amplitude_pairs::diagonal(&mut self.amps, bit(Self::QUBITS, q), d0, d1);
    }

    fn controlled_phase_raw(&mut self, a: usize, b: usize, phase: C<T>) {
        let m = bit(Self::QUBITS, a) | bit(Self::QUBITS, b);
        // CZ negates: `−x` has the bits of `(−1 + 0i)·x` wherever that is not zero (see `amplitude_pairs`).
        let cz = amplitude_pairs::SPECIALISED && phase.re == -T::one() && phase.im == T::zero();
        for (j, amp) in self.amps.iter_mut().enumerate() {
            if j & m == m {
                *amp = if cz { -*amp } else { *amp * phase };
            }
        }
    }

    fn cnot_raw(&mut self, c: usize, t: usize) {
        let cm = bit(Self::QUBITS, c);
        let tm = bit(Self::QUBITS, t);
        for j in 0..D {
            if j & cm != 0 && j & tm == 0 {
                self.amps.swap(j, j | tm);
            }
        }
    }

    fn expectation_raw(&self, p: &PauliString) -> T {
        self.pauli_overlap(p, self).re
    }

    fn probabilities_raw(&self, out: &mut [T]) {
        for (o, a) in out.iter_mut().zip(self.amps.iter()) {
            *o = a.norm_sqr();
        }
    }

    fn probability_one_raw(&self, q: usize) -> T {
        let mask = bit(Self::QUBITS, q);
        self.amps.iter().enumerate().filter(|(j, _)| j & mask != 0).fold(T::zero(), |acc, (_, a)| acc + a.norm_sqr())
    }
}
