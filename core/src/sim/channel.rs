//! Noise channels in Cirq's conventions, with their adjoints (for gradients) and their Pauli or Kraus
//! decompositions (for trajectories).

use crate::error::{check_probability, Error, Result};
use crate::Real;

/// A noise channel. Build it with the validating constructors ([`Channel::depolarize`], …) so its
/// parameters are in range; [`Channel::validate`] re-checks one built by hand.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Channel<T> {
    /// `ρ → (1−p)ρ + p/3 (XρX + YρY + ZρZ)`, Cirq's `depolarize(p)`, p ∈ [0, 3/4]. (Qiskit's λ is 4p/3.)
    Depolarize {
        /// Total error probability.
        p: T,
    },
    /// Cirq's `amplitude_damp(γ)`: Kraus [[1,0],[0,√(1−γ)]] and [[0,√γ],[0,0]], γ ∈ [0, 1].
    AmplitudeDamp {
        /// Decay probability.
        gamma: T,
    },
    /// Cirq's `phase_damp(γ)`: Kraus [[1,0],[0,√(1−γ)]] and [[0,0],[0,√γ]], γ ∈ [0, 1].
    PhaseDamp {
        /// Dephasing probability.
        gamma: T,
    },
    /// X with probability p, Cirq's `bit_flip(p)`, p ∈ [0, 1].
    BitFlip {
        /// Flip probability.
        p: T,
    },
    /// X, Y, Z with probabilities px, py, pz (Cirq's `asymmetric_depolarize`), each ≥ 0, sum ≤ 1.
    Pauli {
        /// Probability of X.
        px: T,
        /// Probability of Y.
        py: T,
        /// Probability of Z.
        pz: T,
    },
    /// Two-qubit depolarizing, Cirq's `depolarize(p, n_qubits=2)`: each of the 15 non-identity Pauli pairs
    /// with probability p/15, p ∈ [0, 15/16].
    Depolarize2 {
        /// Total error probability.
        p: T,
    },
}

impl<T: Real> Channel<T> {
    /// Validated `depolarize(p)`.
    pub fn depolarize(p: T) -> Result<Self> {
        check_probability("p", p.as_f64(), 0.75)?;
        Ok(Channel::Depolarize { p })
    }
    /// Validated `amplitude_damp(γ)`.
    pub fn amplitude_damp(gamma: T) -> Result<Self> {
        check_probability("gamma", gamma.as_f64(), 1.0)?;
        Ok(Channel::AmplitudeDamp { gamma })
    }
    /// Validated `phase_damp(γ)`.
    pub fn phase_damp(gamma: T) -> Result<Self> {
        check_probability("gamma", gamma.as_f64(), 1.0)?;
        Ok(Channel::PhaseDamp { gamma })
    }
    /// Validated `bit_flip(p)`.
    pub fn bit_flip(p: T) -> Result<Self> {
        check_probability("p", p.as_f64(), 1.0)?;
        Ok(Channel::BitFlip { p })
    }
    /// Validated Pauli channel.
    pub fn pauli(px: T, py: T, pz: T) -> Result<Self> {
        check_probability("px", px.as_f64(), 1.0)?;
        check_probability("py", py.as_f64(), 1.0)?;
        check_probability("pz", pz.as_f64(), 1.0)?;
        check_probability("px + py + pz", (px + py + pz).as_f64(), 1.0)?;
        Ok(Channel::Pauli { px, py, pz })
    }
    /// Validated two-qubit depolarize.
    pub fn depolarize2(p: T) -> Result<Self> {
        check_probability("p", p.as_f64(), 15.0 / 16.0)?;
        Ok(Channel::Depolarize2 { p })
    }

    /// Re-checks the parameters (for channels built from their public variants).
    pub fn validate(&self) -> Result<()> {
        match *self {
            Channel::Depolarize { p } => Self::depolarize(p).map(|_| ()),
            Channel::AmplitudeDamp { gamma } => Self::amplitude_damp(gamma).map(|_| ()),
            Channel::PhaseDamp { gamma } => Self::phase_damp(gamma).map(|_| ()),
            Channel::BitFlip { p } => Self::bit_flip(p).map(|_| ()),
            Channel::Pauli { px, py, pz } => Self::pauli(px, py, pz).map(|_| ()),
            Channel::Depolarize2 { p } => Self::depolarize2(p).map(|_| ()),
        }
    }

    /// Number of qubits the channel acts on.
    pub fn arity(&self) -> usize {
        match self {
            Channel::Depolarize2 { .. } => 2,
            _ => 1,
        }
    }

    /// Whether the channel is a mixture of Pauli operators (so a trajectory of it is a random unitary circuit).
    pub fn is_pauli_mixture(&self) -> bool {
        !matches!(self, Channel::AmplitudeDamp { .. } | Channel::PhaseDamp { .. })
    }

    /// Probabilities of (I, X, Y, Z) of a single-qubit Pauli mixture.
    pub fn pauli_probabilities(&self) -> Option<[T; 4]> {
        let (px, py, pz) = match *self {
            Channel::Depolarize { p } => {
                let t = p / T::of(3.0);
                (t, t, t)
            }
            Channel::BitFlip { p } => (p, T::zero(), T::zero()),
            Channel::Pauli { px, py, pz } => (px, py, pz),
            _ => return None,
        };
        Some([T::one() - px - py - pz, px, py, pz])
    }

    /// The channel's action on 2×2 blocks of a density matrix, if it is a single-qubit channel.
    pub fn block_map(&self) -> Option<BlockMap<T>> {
        let one = T::one();
        let z = T::zero();
        Some(match *self {
            Channel::Depolarize { .. } | Channel::BitFlip { .. } | Channel::Pauli { .. } => {
                let [_, px, py, pz] = self.pauli_probabilities()?;
                let flip = px + py;
                let keep_coh = one - px - py - T::of(2.0) * pz;
                BlockMap {
                    pop: [[one - flip, flip], [flip, one - flip]],
                    coh: [[keep_coh, px - py], [px - py, keep_coh]],
                }
            }
            Channel::AmplitudeDamp { gamma } => {
                let s = (one - gamma).sqrt();
                BlockMap { pop: [[one, gamma], [z, one - gamma]], coh: [[s, z], [z, s]] }
            }
            Channel::PhaseDamp { gamma } => {
                let s = (one - gamma).sqrt();
                BlockMap { pop: [[one, z], [z, one]], coh: [[s, z], [z, s]] }
            }
            Channel::Depolarize2 { .. } => return None,
        })
    }

    /// Whether the channel does nothing (all its probabilities are zero).
    pub fn is_identity(&self) -> bool {
        let z = T::zero();
        match *self {
            Channel::Depolarize { p } | Channel::BitFlip { p } | Channel::Depolarize2 { p } => p == z,
            Channel::AmplitudeDamp { gamma } | Channel::PhaseDamp { gamma } => gamma == z,
            Channel::Pauli { px, py, pz } => px == z && py == z && pz == z,
        }
    }
}

/// A single-qubit channel's action on each 2×2 block `[[a, b], [c, d]]` of a density matrix (rows and columns
/// differing only in the channel's qubit): `(a, d) ← pop·(a, d)` and `(b, c) ← coh·(b, c)`.
///
/// Every single-qubit channel here keeps populations and coherences apart, so this 8-number form is exact,
/// closed under composition (consecutive channels on a qubit merge into one), and its Hilbert–Schmidt adjoint
/// is the transpose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockMap<T> {
    /// Populations: `[a', d'] = pop · [a, d]`.
    pub pop: [[T; 2]; 2],
    /// Coherences: `[b', c'] = coh · [b, c]`.
    pub coh: [[T; 2]; 2],
}

impl<T: Real> BlockMap<T> {
    /// The identity map.
    pub fn identity() -> Self {
        let (o, z) = (T::one(), T::zero());
        BlockMap { pop: [[o, z], [z, o]], coh: [[o, z], [z, o]] }
    }

    /// The Hilbert–Schmidt adjoint `E†` (Heisenberg picture), used to carry Λ backwards.
    pub fn adjoint(&self) -> Self {
        let t = |m: [[T; 2]; 2]| [[m[0][0], m[1][0]], [m[0][1], m[1][1]]];
        BlockMap { pop: t(self.pop), coh: t(self.coh) }
    }

    /// `self ∘ first`: apply `first`, then `self`.
    pub fn after(&self, first: &Self) -> Self {
        let mul = |a: [[T; 2]; 2], b: [[T; 2]; 2]| {
            let mut r = [[T::zero(); 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
                }
            }
            r
        };
        BlockMap { pop: mul(self.pop, first.pop), coh: mul(self.coh, first.coh) }
    }
}

/// Convenience for error messages elsewhere: a two-qubit channel where one qubit is required.
pub(crate) fn require_single<T: Real>(channel: &Channel<T>) -> Result<()> {
    if channel.arity() == 1 {
        Ok(())
    } else {
        Err(Error::UnsupportedChannel)
    }
}
