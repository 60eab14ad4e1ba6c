//! Mixed states: `DensityMatrix<T, D>`, the exact representation of noisy circuits.

use crate::error::{Error, Result};
use crate::sim::channel::{BlockMap, Channel};
use crate::sim::complex::{modulus, zero, Mat2, C};
use crate::sim::pauli::{i_power, PauliString};
use crate::sim::state::{bit, pauli_phase, qubits_of, QuantumState};
use crate::sim::statevector::StateVector;
use crate::Real;

/// A density matrix of `n = log2(D)` qubits, `ρ[row][col]`, qubit 0 the most significant bit.
///
/// The same storage also holds the Hermitian adjoint operators of reverse-mode gradients (`Λ`), which are not
/// states: the crate's kernels are linear and do not care.
#[derive(Clone, Debug, PartialEq)]
pub struct DensityMatrix<T, const D: usize> {
    pub(crate) m: [[C<T>; D]; D],
}

impl<T: Real, const D: usize> DensityMatrix<T, D> {
    /// Number of qubits (a compile-time error unless `D` is a power of two).
    pub const QUBITS: usize = qubits_of(D);

    /// |0…0⟩⟨0…0|.
    pub fn new() -> Self {
        let mut s = Self::zeroed();
        s.m[0][0] = C::new(T::one(), T::zero());
        s
    }

    /// The all-zero operator (not a state): the starting point of adjoints and accumulators.
    pub fn zeroed() -> Self {
        let _ = Self::QUBITS;
        DensityMatrix { m: [[zero(); D]; D] }
    }

    /// |index⟩⟨index|.
    pub fn basis(index: usize) -> Result<Self> {
        if index >= D {
            return Err(Error::IndexOutOfRange { index, len: D });
        }
        let mut s = Self::zeroed();
        s.m[index][index] = C::new(T::one(), T::zero());
        Ok(s)
    }

    /// I/D, the maximally mixed state.
    pub fn maximally_mixed() -> Self {
        let mut s = Self::zeroed();
        let v = T::one() / T::of(D as f64);
        for (i, row) in s.m.iter_mut().enumerate() {
            row[i] = C::new(v, T::zero());
        }
        s
    }

    /// |ψ⟩⟨ψ|.
    pub fn from_statevector(psi: &StateVector<T, D>) -> Self {
        let mut s = Self::zeroed();
        let a = psi.amplitudes();
        for (i, row) in s.m.iter_mut().enumerate() {
            for (j, e) in row.iter_mut().enumerate() {
                *e = a[i] * a[j].conj();
            }
        }
        s
    }

    /// A density matrix from entries, checked to be finite, Hermitian and of unit trace within the scalar's
    /// tolerance (positivity is the caller's promise: checking it needs an eigen solver).
    pub fn from_entries(m: [[C<T>; D]; D]) -> Result<Self> {
        let s = DensityMatrix { m };
        let tol = T::tolerance();
        for i in 0..D {
            for j in 0..D {
                let e = s.m[i][j];
                if !e.re.is_finite() || !e.im.is_finite() {
                    return Err(Error::NonFinite);
                }
                if modulus(e - s.m[j][i].conj()) > tol {
                    return Err(Error::NotNormalisable);
                }
            }
        }
        if (s.trace().re - T::one()).abs() > tol {
            return Err(Error::NotNormalisable);
        }
        Ok(s)
    }

    /// The entries.
    pub fn entries(&self) -> &[[C<T>; D]; D] {
        &self.m
    }

    /// Tr ρ.
    pub fn trace(&self) -> C<T> {
        (0..D).fold(zero(), |acc, i| acc + self.m[i][i])
    }

    /// Tr(ρ²): 1 for pure states, 1/D for the maximally mixed one.
    pub fn purity(&self) -> T {
        // ρ is Hermitian, so Tr(ρ²) = Σ |ρ_ij|².
        self.m.iter().flat_map(|r| r.iter()).fold(T::zero(), |acc, e| acc + e.norm_sqr())
    }

    /// Largest |ρ_ij − conj(ρ_ji)| (NaN if an entry is NaN).
    pub fn hermiticity_defect(&self) -> T {
        let mut worst = T::zero();
        for i in 0..D {
            for j in 0..D {
                let d = modulus(self.m[i][j] - self.m[j][i].conj());
                // `max` would drop a NaN: a matrix with one is as far from Hermitian as it gets.
                if d.is_nan() {
                    return d;
                }
                worst = worst.max(d);
            }
        }
        worst
    }

    /// Tr(A·B) for Hermitian `A` (an adjoint Λ) and `B` (a state): `Σ_ij A_ij B_ji`.
    pub fn trace_product(&self, other: &Self) -> C<T> {
        let mut acc = zero();
        for i in 0..D {
            for j in 0..D {
                acc = acc + self.m[i][j] * other.m[j][i];
            }
        }
        acc
    }

    /// Sets `self = Σ_k w_k P_k`: the adjoint seed for the loss `Σ_k w_k ⟨P_k⟩`.
    pub fn set_weighted_paulis(&mut self, paulis: &[PauliString], weights: &[T]) {
        self.m = [[zero(); D]; D];
        for (p, &w) in paulis.iter().zip(weights) {
            if w == T::zero() {
                continue;
            }
            let (xm, zm) = p.basis_masks(Self::QUBITS);
            let (r, i) = i_power(p.y_count());
            let base = (T::of(r as f64), T::of(i as f64));
            // P = Σ_j c(j) |j⊕x⟩⟨j|.
            for j in 0..D {
                let (pr, pi) = pauli_phase(j, zm, base);
                self.m[j ^ xm][j] = self.m[j ^ xm][j] + C::new(pr * w, pi * w);
            }
        }
    }

    /// Two distinct rows, mutably: `i < j`.
    #[inline(always)]
    pub(crate) fn row_pair(&mut self, i: usize, j: usize) -> (&mut [C<T>; D], &mut [C<T>; D]) {
        let (top, bottom) = self.m.split_at_mut(j);
        (&mut top[i], &mut bottom[0])
    }
}

impl<T: Real, const D: usize> DensityMatrix<T, D> {
    /// Applies a channel on `qubits` (one or two, matching its arity), after checking them.
    pub fn apply_channel(&mut self, channel: &Channel<T>, qubits: &[usize]) -> Result<()> {
        channel.validate()?;
        let q = crate::sim::state::check_qubits(qubits, channel.arity(), Self::QUBITS)?;
        self.channel_raw(channel, q);
        Ok(())
    }

    /// Applies a validated channel; unchecked qubits.
    #[inline]
    pub(crate) fn channel_raw(&mut self, channel: &Channel<T>, q: [usize; 2]) {
        match channel.block_map() {
            Some(map) => self.block_map_raw(&map, q[0]),
            None => {
                if let Channel::Depolarize2 { p } = *channel {
                    self.depolarize2_raw(q[0], q[1], p)
                }
            }
        }
    }

    /// Applies the adjoint channel `E†` (for carrying a gradient's Λ backwards).
    #[inline]
    pub(crate) fn channel_adjoint_raw(&mut self, channel: &Channel<T>, q: [usize; 2]) {
        match channel.block_map() {
            Some(map) => self.block_map_raw(&map.adjoint(), q[0]),
            None => {
                if let Channel::Depolarize2 { p } = *channel {
                    self.depolarize2_raw(q[0], q[1], p)
                }
            }
        }
    }

    /// Applies a single-qubit channel's block map to qubit `q` (of a state, or of an adjoint operator).
    pub(crate) fn block_map_raw(&mut self, map: &BlockMap<T>, q: usize) {
        let mask = bit(Self::QUBITS, q);
        let [[paa, pad], [pda, pdd]] = map.pop;
        let [[cbb, cbc], [ccb, ccc]] = map.coh;
        // Depolarizing-like maps have symmetric coherence blocks with no mixing; skip the dead products.
        let coh_diagonal = cbc == T::zero() && ccb == T::zero();
        for rb in (0..D).step_by(2 * mask) {
            for i in rb..rb + mask {
                let (ri, rj) = self.row_pair(i, i | mask);
                for cb in (0..D).step_by(2 * mask) {
                    for c in cb..cb + mask {
                        let c2 = c | mask;
                        let (a, b, cc, d) = (ri[c], ri[c2], rj[c], rj[c2]);
                        ri[c] = a * paa + d * pad;
                        rj[c2] = a * pda + d * pdd;
                        if coh_diagonal {
                            ri[c2] = b * cbb;
                            rj[c] = cc * ccc;
                        } else {
                            ri[c2] = b * cbb + cc * cbc;
                            rj[c] = b * ccb + cc * ccc;
                        }
                    }
                }
            }
        }
    }

    /// Two-qubit depolarizing on qubits `a ≠ b`: `ρ → (1 − 16p/15)ρ + (4p/15)·Tr_ab(ρ) ⊗ I_ab`.
    ///
    /// The sum over all 16 Pauli pairs `Σ PρP = 4·Tr_ab(ρ)⊗I`, so the 15 non-identity terms need no products.
    /// The map is self-adjoint (a Pauli mixture), so the same call carries adjoints backwards.
    pub(crate) fn depolarize2_raw(&mut self, a: usize, b: usize, p: T) {
        let n = Self::QUBITS;
        let (ma, mb) = (bit(n, a), bit(n, b));
        let m = ma | mb;
        let keep = T::one() - T::of(16.0 / 15.0) * p;
        let mix = T::of(4.0 / 15.0) * p;
        let offs = [0, mb, ma, m];
        for r in 0..D {
            if r & m != 0 {
                continue;
            }
            for c in 0..D {
                if c & m != 0 {
                    continue;
                }
                // The 4×4 block of rows r|o and columns c|o': its diagonal (o = o') mixes through the partial trace.
                let mut tr: C<T> = crate::sim::complex::zero();
                for &o in &offs {
                    tr = tr + self.m[r | o][c | o];
                }
                for &o in &offs {
                    for &o2 in &offs {
                        let e = &mut self.m[r | o][c | o2];
                        *e = *e * keep;
                        if o == o2 {
                            *e = *e + tr * mix;
                        }
                    }
                }
            }
        }
    }
}

impl<T: Real, const D: usize> Default for DensityMatrix<T, D> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const D: usize> QuantumState<T> for DensityMatrix<T, D> {
    fn qubits(&self) -> usize {
        Self::QUBITS
    }

    fn reset(&mut self) {
        self.m = [[zero(); D]; D];
        self.m[0][0] = C::new(T::one(), T::zero());
    }

    fn single_raw(&mut self, q: usize, u: &Mat2<T>) {
        let mask = bit(Self::QUBITS, q);
        let [[u00, u01], [u10, u11]] = *u;
        let (v00, v01, v10, v11) = (u00.conj(), u01.conj(), u10.conj(), u11.conj());
        let h = C::new(T::FRAC_1_SQRT_2(), T::zero());
        if u00 == h && u01 == h && u10 == h && u11 == -h {
            // Hadamard: HBH = ½(±a±b±c±d) exactly. Through the matrix, the rounded 1/√2 would scale the trace
            // by 2·h² ≠ 1 at every H (1 − 6e-8 in f32), a drift that accumulates over long circuits.
            let half = T::of(0.5);
            for rb in (0..D).step_by(2 * mask) {
                for i in rb..rb + mask {
                    let (ri, rj) = self.row_pair(i, i | mask);
                    for cb in (0..D).step_by(2 * mask) {
                        for c in cb..cb + mask {
                            let c2 = c | mask;
                            let (a, b, cc, d) = (ri[c], ri[c2], rj[c], rj[c2]);
                            let (s1, s2, s3, s4) = (a + b, cc + d, a - b, cc - d);
                            ri[c] = (s1 + s2) * half;
                            ri[c2] = (s3 + s4) * half;
                            rj[c] = (s1 - s2) * half;
                            rj[c2] = (s3 - s4) * half;
                        }
                    }
                }
            }
            return;
        }
        // ρ ← UρU† one 2×2 block at a time: rows (i, i|mask) × columns (c, c|mask), a single pass over memory.
        for rb in (0..D).step_by(2 * mask) {
            for i in rb..rb + mask {
                let (ri, rj) = self.row_pair(i, i | mask);
                for cb in (0..D).step_by(2 * mask) {
                    for c in cb..cb + mask {
                        let c2 = c | mask;
                        let (a, b, cc, d) = (ri[c], ri[c2], rj[c], rj[c2]);
                        let t00 = u00 * a + u01 * cc;
                        let t01 = u00 * b + u01 * d;
                        let t10 = u10 * a + u11 * cc;
                        let t11 = u10 * b + u11 * d;
                        ri[c] = t00 * v00 + t01 * v01;
                        ri[c2] = t00 * v10 + t01 * v11;
                        rj[c] = t10 * v00 + t11 * v01;
                        rj[c2] = t10 * v10 + t11 * v11;
                    }
                }
            }
        }
    }

    fn diagonal_raw(&mut self, q: usize, d0: C<T>, d1: C<T>) {
        let mask = bit(Self::QUBITS, q);
        // ρ_rc ← d(r)·conj(d(c))·ρ_rc; the four products depend only on the two bits. The gate is unitary, so
        // |d0|² = |d1|² = 1 exactly: using 1 keeps the diagonal (and the trace) untouched instead of rounding it.
        let one = C::new(T::one(), T::zero());
        let f = [[one, d0 * d1.conj()], [d1 * d0.conj(), one]];
        for (r, row) in self.m.iter_mut().enumerate() {
            let fr = &f[(r & mask != 0) as usize];
            for block in row.chunks_exact_mut(2 * mask) {
                let (lo, hi) = block.split_at_mut(mask);
                for e in lo.iter_mut() {
                    *e = *e * fr[0];
                }
                for e in hi.iter_mut() {
                    *e = *e * fr[1];
                }
            }
        }
    }

    fn controlled_phase_raw(&mut self, a: usize, b: usize, phase: C<T>) {
        let m = bit(Self::QUBITS, a) | bit(Self::QUBITS, b);
        let pc = phase.conj();
        for (r, row) in self.m.iter_mut().enumerate() {
            let rin = r & m == m;
            for (c, e) in row.iter_mut().enumerate() {
                let cin = c & m == m;
                match (rin, cin) {
                    (true, false) => *e = *e * phase,
                    (false, true) => *e = *e * pc,
                    // Both inside: phase·conj(phase) = 1.
                    _ => {}
                }
            }
        }
    }

    fn cnot_raw(&mut self, c: usize, t: usize) {
        let cm = bit(Self::QUBITS, c);
        let tm = bit(Self::QUBITS, t);
        for j in 0..D {
            if j & cm != 0 && j & tm == 0 {
                self.m.swap(j, j | tm);
            }
        }
        for row in self.m.iter_mut() {
            for j in 0..D {
                if j & cm != 0 && j & tm == 0 {
                    row.swap(j, j | tm);
                }
            }
        }
    }

    fn expectation_raw(&self, p: &PauliString) -> T {
        let (xm, zm) = p.basis_masks(Self::QUBITS);
        let (r, i) = i_power(p.y_count());
        let base = (T::of(r as f64), T::of(i as f64));
        // Tr(ρP) = Σ_j c(j) ρ_{j, j⊕x} with P|j⟩ = c(j)|j⊕x⟩.
        let mut acc = zero();
        for j in 0..D {
            let (pr, pi) = pauli_phase(j, zm, base);
            acc = acc + self.m[j][j ^ xm] * C::new(pr, pi);
        }
        acc.re
    }

    fn probabilities_raw(&self, out: &mut [T]) {
        for (i, o) in out.iter_mut().enumerate().take(D) {
            *o = self.m[i][i].re;
        }
    }

    fn probability_one_raw(&self, q: usize) -> T {
        let mask = bit(Self::QUBITS, q);
        (0..D).filter(|j| j & mask != 0).fold(T::zero(), |acc, j| acc + self.m[j][j].re)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermiticity_defect_reports_nan() {
        let mut rho = DensityMatrix::<f64, 4>::new();
        assert_eq!(rho.hermiticity_defect(), 0.0);
        rho.m[1][2] = C::new(0.25, 0.0);
        assert_eq!(rho.hermiticity_defect(), 0.25);
        rho.m[3][0] = C::new(f64::NAN, 0.0);
        assert!(rho.hermiticity_defect().is_nan());
    }
}
