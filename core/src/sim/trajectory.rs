//! Quantum trajectories: one stochastic statevector run per sample, each exact; their mean is the
//! density-matrix result (TensorFlow Quantum's NoisyPQC estimator).
//!
//! Pauli channels become a randomly chosen Pauli; amplitude and phase damping become quantum jumps (a Kraus
//! operator chosen with its Born probability, then renormalised).

use crate::sim::channel::Channel;
use crate::sim::complex::{c, Mat2};
use crate::sim::gate::{Gate, GateKind};
use crate::sim::rng::{below, uniform01, Rng};
use crate::sim::state::QuantumState;
use crate::sim::statevector::StateVector;
use crate::Real;

/// The Paulis a trajectory applied, two bits per qubit per moment (0 I, 1 X, 2 Y, 3 Z), so a gradient can
/// undo them on the way back.
pub type PauliRecord = [u32];

/// Applies Pauli `k` (1 X, 2 Y, 3 Z) to qubit `q`.
#[inline]
pub(crate) fn apply_pauli<T: Real, S: QuantumState<T>>(s: &mut S, q: usize, k: u32) {
    let kind = match k {
        1 => GateKind::X,
        2 => GateKind::Y,
        3 => GateKind::Z,
        _ => return,
    };
    let g: Gate<T> = kind.resolve(T::zero(), &[[c(T::zero(), T::zero()); 2]; 2]);
    s.gate_raw(&g, [q, q]);
}

/// Draws a Pauli index from a single-qubit mixture's (I, X, Y, Z) probabilities.
#[inline]
fn draw_pauli<T: Real, R: Rng + ?Sized>(probs: &[T; 4], rng: &mut R) -> u32 {
    let u = uniform01(rng);
    let mut acc = 0.0;
    for (k, p) in probs.iter().enumerate().skip(1) {
        acc += p.as_f64();
        if u < acc {
            return k as u32;
        }
    }
    0
}

/// Applies one stochastic realisation of `ch` on `q`, adding any Pauli drawn to `word`.
pub(crate) fn jump<T: Real, const D: usize, R: Rng + ?Sized>(
    psi: &mut StateVector<T, D>,
    ch: &Channel<T>,
    q: [usize; 2],
    rng: &mut R,
    word: &mut u32,
) {
    match *ch {
        Channel::AmplitudeDamp { gamma } | Channel::PhaseDamp { gamma } => {
            let p1 = psi.probability_one_raw(q[0]);
            let p_jump = gamma * p1;
            let z = T::zero();
            let k: Mat2<T> = if uniform01(rng) < p_jump.as_f64() {
                let s = T::one() / p_jump.sqrt() * gamma.sqrt();
                if matches!(ch, Channel::AmplitudeDamp { .. }) {
                    [[c(z, z), c(s, z)], [c(z, z), c(z, z)]]
                } else {
                    [[c(z, z), c(z, z)], [c(z, z), c(s, z)]]
                }
            } else {
                let norm = T::one() / (T::one() - p_jump).sqrt();
                [[c(norm, z), c(z, z)], [c(z, z), c((T::one() - gamma).sqrt() * norm, z)]]
            };
            psi.single_raw(q[0], &k);
        }
        _ => {
            let mut drawn = 0u32;
            if draw_paulis(ch, q, rng, &mut drawn) {
                apply_word(psi, drawn, q);
                *word ^= drawn;
            }
        }
    }
}

/// Draws one stochastic realisation of a Pauli channel `ch` on `q` into `word` (two bits per qubit) without
/// touching a state: Pauli draws do not depend on it, so a trajectory's whole record can be drawn first.
/// Returns `false` (drawing nothing) for channels that are not Pauli mixtures.
///
/// Draws are XORed in: with I, X, Y, Z as 0–3, XOR is the Pauli product up to a global phase, so two
/// channels meeting on one qubit in a moment (a hardware model's gate error and idling error) record their
/// product. On distinct qubits it is the same as OR.
pub(crate) fn draw_paulis<T: Real, R: Rng + ?Sized>(
    ch: &Channel<T>,
    q: [usize; 2],
    rng: &mut R,
    word: &mut u32,
) -> bool {
    match *ch {
        Channel::Depolarize2 { p } => {
            // One of the 15 non-identity Pauli pairs, each with probability p/15.
            if uniform01(rng) < p.as_f64() {
                let k = below(rng, 15) as u32 + 1;
                *word ^= ((k / 4) << (2 * q[0])) | ((k % 4) << (2 * q[1]));
            }
            true
        }
        _ => match ch.pauli_probabilities() {
            Some(probs) => {
                *word ^= draw_pauli(&probs, rng) << (2 * q[0]);
                true
            }
            None => false,
        },
    }
}

/// Applies a record word's Paulis (two bits per qubit) on all `n` qubits.
#[inline]
pub(crate) fn apply_record_word<T: Real, S: QuantumState<T>>(s: &mut S, n: usize, word: u32) {
    for q in 0..n {
        apply_pauli(s, q, (word >> (2 * q)) & 3);
    }
}

/// Applies the Paulis of `word` on the qubits `q` (one or two).
#[inline]
pub(crate) fn apply_word<T: Real, S: QuantumState<T>>(s: &mut S, word: u32, q: [usize; 2]) {
    apply_pauli(s, q[0], (word >> (2 * q[0])) & 3);
    if q[1] != q[0] {
        apply_pauli(s, q[1], (word >> (2 * q[1])) & 3);
    }
}
