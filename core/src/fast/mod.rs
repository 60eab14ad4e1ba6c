//! Fast exact engines: the same expectations and gradients as [`crate::gradient::DensityTape`] and
//! [`crate::gradient::StateTape`] (which stay the reference), from compiled programs.
//!
//! - [`pauli`]: noisy circuits in the Pauli basis. `ρ = 2⁻ⁿ Σ_P c_P P` with real `c_P = ⟨P⟩`: gates are
//!   rotations of three coefficients at a time, Cliffords signed permutations, every channel a real affine
//!   map. Consecutive single-qubit operations on a qubit fuse into one map, and depolarizing noise — which
//!   commutes with every single-qubit unitary — waits until a two-qubit gate or the observables need it.
//! - [`statevector`]: noiseless circuits with the same fusion, diagonal gates as sign flips and phases.
//!
//! A program is compiled once per parameter vector (angles of trainable gates resolved, noise placed) and
//! bound per sample (only encoded inputs change); every part is fixed-capacity and allocation-free.

pub mod pauli;
pub mod ptm;
pub mod statevector;

use crate::circuit::{Angle, Op};
use crate::Real;

/// Bit-exact equality (so that `-0.0` and `0.0` keys differ: a cached program reproduces a fresh one exactly).
#[inline]
pub(crate) fn same<T: Real>(a: T, b: T) -> bool {
    a == b && a.is_sign_negative() == b.is_sign_negative()
}

/// How a gate's angle enters a compiled program.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Source {
    /// A constant: fused with its neighbours, no gradient.
    Fixed,
    /// A parameter: resolved when compiling, differentiated.
    Param,
    /// An encoded input: resolved per sample, differentiated.
    Encoded,
}

#[inline]
pub(crate) fn source<T>(op: &Op<T>) -> Source {
    match op.angle {
        Angle::Fixed(_) => Source::Fixed,
        Angle::Param(_) => Source::Param,
        Angle::Encoded { .. } => Source::Encoded,
    }
}

/// The Bloch axis of RX/RY/RZ (0/1/2).
#[inline]
pub(crate) fn axis_of(kind: crate::gate::GateKind) -> Option<u8> {
    match kind {
        crate::gate::GateKind::Rx => Some(0),
        crate::gate::GateKind::Ry => Some(1),
        crate::gate::GateKind::Rz => Some(2),
        _ => None,
    }
}
