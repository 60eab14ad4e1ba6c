//! The gate set, as resolved gates with numeric angles, and their matrices and generators.

use crate::sim::complex::{c, cis, one, zero, Mat2, C};
use crate::Real;

/// The kind of a gate, without its angle: what circuits store and parsers name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum GateKind {
    /// `exp(-iθX/2)`.
    Rx,
    /// `exp(-iθY/2)`.
    Ry,
    /// `exp(-iθZ/2)` (Cirq's `rz`, not `ZPowGate`).
    Rz,
    /// Hadamard.
    H,
    /// Pauli X.
    X,
    /// Pauli Y.
    Y,
    /// Pauli Z.
    Z,
    /// Phase gate diag(1, i).
    S,
    /// A general 2×2 unitary.
    U,
    /// Controlled Z.
    #[default]
    Cz,
    /// Controlled NOT, qubits (control, target).
    Cnot,
    /// diag(1, 1, 1, e^{iθ}) (Cirq's `cphase`).
    CPhase,
}

impl GateKind {
    /// Number of qubits the gate acts on.
    pub const fn arity(self) -> usize {
        match self {
            GateKind::Cz | GateKind::Cnot | GateKind::CPhase => 2,
            _ => 1,
        }
    }

    /// Whether the gate takes an angle.
    pub const fn has_angle(self) -> bool {
        matches!(self, GateKind::Rx | GateKind::Ry | GateKind::Rz | GateKind::CPhase)
    }
}

/// A gate with its numeric angle, ready to apply.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gate<T> {
    /// A single-qubit gate given by its matrix.
    Single(Mat2<T>),
    /// A diagonal single-qubit gate diag(d0, d1): applied as phases, never as a matrix product.
    Diagonal(C<T>, C<T>),
    /// Controlled Z.
    Cz,
    /// Controlled NOT (control first).
    Cnot,
    /// diag(1, 1, 1, phase).
    CPhase(C<T>),
}

/// The generator `G` with `dU/dθ = -i/2 · G · U`, for gradient traces `Im Tr(Λ G ρ)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Generator {
    /// X on the gate's qubit.
    X,
    /// Y on the gate's qubit.
    Y,
    /// Z on the gate's qubit.
    Z,
    /// `-2 |11⟩⟨11|` on the gate's two qubits (CPhase).
    MinusTwoP11,
}

impl GateKind {
    /// Resolves the kind and an angle (ignored by fixed gates) into an applicable gate; `u` is the matrix of
    /// a [`GateKind::U`].
    pub fn resolve<T: Real>(self, angle: T, u: &Mat2<T>) -> Gate<T> {
        let half = angle * T::of(0.5);
        match self {
            GateKind::Rx => {
                let (s, co) = half.sin_cos();
                Gate::Single([[c(co, T::zero()), c(T::zero(), -s)], [c(T::zero(), -s), c(co, T::zero())]])
            }
            GateKind::Ry => {
                let (s, co) = half.sin_cos();
                Gate::Single([[c(co, T::zero()), c(-s, T::zero())], [c(s, T::zero()), c(co, T::zero())]])
            }
            GateKind::Rz => Gate::Diagonal(cis(-half), cis(half)),
            GateKind::H => {
                let h = T::FRAC_1_SQRT_2();
                Gate::Single([[c(h, T::zero()), c(h, T::zero())], [c(h, T::zero()), c(-h, T::zero())]])
            }
            GateKind::X => Gate::Single([[zero(), one()], [one(), zero()]]),
            GateKind::Y => Gate::Single([[zero(), c(T::zero(), -T::one())], [c(T::zero(), T::one()), zero()]]),
            GateKind::Z => Gate::Diagonal(one(), c(-T::one(), T::zero())),
            GateKind::S => Gate::Diagonal(one(), c(T::zero(), T::one())),
            GateKind::U => Gate::Single(*u),
            GateKind::Cz => Gate::Cz,
            GateKind::Cnot => Gate::Cnot,
            GateKind::CPhase => Gate::CPhase(cis(angle)),
        }
    }

    /// The generator of a parametrised gate (`None` for fixed gates).
    pub const fn generator(self) -> Option<Generator> {
        match self {
            GateKind::Rx => Some(Generator::X),
            GateKind::Ry => Some(Generator::Y),
            GateKind::Rz => Some(Generator::Z),
            GateKind::CPhase => Some(Generator::MinusTwoP11),
            _ => None,
        }
    }

    /// The shift `s` of the exact parameter-shift rule `df/dθ = c·(f(θ+s) − f(θ−s))` and its factor `c`.
    /// RX/RY/RZ have eigenvalues ±1/2 of θ·G/2, so `s = π/2, c = 1/2`; CPhase has generator eigenvalues {0, 1},
    /// the same two-term rule.
    pub fn shift_rule<T: Real>(self) -> Option<(T, T)> {
        self.generator().map(|_| (T::FRAC_PI_2(), T::of(0.5)))
    }
}

impl<T: Real> Gate<T> {
    /// The inverse (conjugate transpose) gate.
    pub fn dagger(&self) -> Gate<T> {
        match *self {
            Gate::Single(m) => Gate::Single(crate::sim::complex::mat2_dagger(&m)),
            Gate::Diagonal(a, b) => Gate::Diagonal(a.conj(), b.conj()),
            Gate::Cz => Gate::Cz,
            Gate::Cnot => Gate::Cnot,
            Gate::CPhase(p) => Gate::CPhase(p.conj()),
        }
    }

    /// The 2×2 matrix of a single-qubit gate (diagonal ones included), for fusion.
    pub fn matrix(&self) -> Option<Mat2<T>> {
        match *self {
            Gate::Single(m) => Some(m),
            Gate::Diagonal(a, b) => Some([[a, zero()], [zero(), b]]),
            _ => None,
        }
    }
}
