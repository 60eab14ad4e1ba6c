//! Fast exact engines: the same expectations and gradients as [`crate::grad::DensityTape`] and
//! [`crate::grad::StateTape`] (which stay the reference), from compiled programs.
//!
//! - [`pauli`]: noisy circuits in the Pauli basis. `ρ = 2⁻ⁿ Σ_P c_P P` with real `c_P = ⟨P⟩`: gates are
//!   rotations of three coefficients at a time, Cliffords signed permutations, every channel a real affine
//!   map. Consecutive single-qubit operations on a qubit fuse into one map, and depolarizing noise — which
//!   commutes with every single-qubit unitary — waits until a two-qubit gate or the observables need it.
//! - [`statevector`]: noiseless circuits with the same fusion, diagonal gates as sign flips and phases; its
//!   [`statevector::BatchStateTape`] runs several samples of one program side by side (a DQN update's batch),
//!   bit-identical to running them one at a time.
//!
//! A program is compiled once per parameter vector (angles of trainable gates resolved, noise placed) and
//! bound per sample (only encoded inputs change); every part is fixed-capacity and allocation-free. Both
//! engines implement [`CompiledEngine`], through which [`exact::ExactEngine`] caches and runs either.

pub mod exact;
#[allow(unsafe_code)] // CPUID, and calling the kernels' AVX copies; the only unsafe code of the core
pub mod isa;
mod lanes;
pub mod pauli;
pub mod ptm;
pub mod statevector;

use crate::error::Result;
use crate::sim::circuit::{Angle, Op};
use crate::sim::noise::NoiseModel;
use crate::sim::problem::Problem;
use crate::Real;

/// A compiled exact engine: the workspace (tape) that runs its [`CompiledEngine::Program`] — a circuit compiled
/// for one parameter vector under one noise model, then bound to one sample at a time — forward, and back for
/// the vector-Jacobian product. Implemented by [`pauli::PauliTape`] (noisy circuits) and
/// [`statevector::FastStateTape`] (noiseless ones).
pub trait CompiledEngine<T: Real, const CAP: usize>: Default {
    /// The compiled circuit.
    type Program: Default;

    /// Whether this engine simulates circuits under `noise` (others fail to compile with
    /// [`crate::Error::UnsupportedChannel`]).
    fn handles(noise: &NoiseModel<T>) -> bool;

    /// Whether `program` was compiled from the problem's circuit (same number of ops: the caller keeps the
    /// circuit), parameters (bit for bit) and noise, so it can be bound to the problem's inputs as it is.
    fn matches(program: &Self::Program, problem: &Problem<'_, T, CAP>) -> bool;

    /// Compiles the problem's circuit for its parameters and noise into `program` (inputs are not read).
    fn compile(program: &mut Self::Program, problem: &Problem<'_, T, CAP>) -> Result<()>;

    /// Binds a compiled `program` to the problem's inputs (one sample).
    fn bind(program: &mut Self::Program, problem: &Problem<'_, T, CAP>) -> Result<()>;

    /// Runs a bound program from |0…0⟩ and writes the expectations of the problem's observables to `out`.
    fn forward(&mut self, program: &Self::Program, problem: &Problem<'_, T, CAP>, out: &mut [T]) -> Result<()>;

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` to `grad` for the last [`CompiledEngine::forward`] (same program,
    /// bound to the same sample, and problem).
    fn backward(
        &mut self,
        program: &Self::Program,
        problem: &Problem<'_, T, CAP>,
        weights: &[T],
        grad: &mut [T],
    ) -> Result<()>;
}

/// Bit-exact equality (so that `-0.0` and `0.0` keys differ: a cached program reproduces a fresh one exactly).
#[inline]
pub(crate) fn same<T: Real>(a: T, b: T) -> bool {
    a == b && a.is_sign_negative() == b.is_sign_negative()
}

/// `same` on every element, eight at a time without early exit inside a chunk (so it vectorizes).
#[inline]
pub(crate) fn same_slices<T: Real>(a: &[T], b: &[T]) -> bool {
    a.len() == b.len()
        && a.chunks(8).zip(b.chunks(8)).all(|(x, y)| x.iter().zip(y).fold(true, |ok, (p, q)| ok & same(*p, *q)))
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

/// The angle of an encoded op and `f'(u)` (the gradient's chain factor), sharing one `tanh`.
#[inline]
pub(crate) fn encoded<T: Real>(op: &Op<T>, params: &[T], inputs: &[T]) -> (T, T) {
    encoded_angle(&op.angle, params, inputs)
}

/// [`encoded`] from the angle source alone.
#[inline]
pub(crate) fn encoded_angle<T: Real>(angle: &Angle<T>, params: &[T], inputs: &[T]) -> (T, T) {
    match *angle {
        Angle::Encoded { input, scale, encoding } => {
            let u = params[scale as usize] * inputs[input as usize];
            let a = encoding.apply(u);
            let d = match encoding {
                // Encoding::derivative recomputes the same tanh: 1 − t², bit for bit.
                crate::sim::encoding::Encoding::Tanh => T::one() - a * a,
                e => e.derivative(u),
            };
            (a, d)
        }
        Angle::Fixed(a) => (a, T::zero()),
        Angle::Param(i) => (params[i as usize], T::one()),
    }
}

/// [`crate::grad::accumulate`] with the encoding's derivative `d` already known.
#[inline]
pub(crate) fn accumulate<T: Real>(op: &Op<T>, g: T, d: T, inputs: &[T], grad: &mut [T]) {
    match op.angle {
        Angle::Fixed(_) => {}
        Angle::Param(i) => grad[i as usize] = grad[i as usize] + g,
        Angle::Encoded { input, scale, .. } => {
            grad[scale as usize] = grad[scale as usize] + g * d * inputs[input as usize];
        }
    }
}

/// A trainable gate whose gradient is `v · ω`, with `ω` its block's correlation at the block's output and
/// `v = Q e_axis` (the Bloch rotation `Q` of the block's gates after it applied to its axis). Known when
/// compiling for the gates after the block's last encoded rotation (and that rotation itself).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Grad<T> {
    pub op: u16,
    pub v: [T; 3],
}

/// Marks a block without a dynamic suffix walk.
pub(crate) const NO_SPLIT: u16 = u16::MAX;

/// The checks of [`crate::sim::circuit::Circuit::check_lengths`] that a bound sample needs: lengths, and every
/// parameter and input finite (one pass without early exit, so it vectorizes). Encoded angles that overflow
/// are caught where `bind` computes them.
pub(crate) fn check_sample<T: Real, const CAP: usize>(
    circuit: &crate::sim::circuit::Circuit<T, CAP>,
    params: &[T],
    inputs: &[T],
) -> crate::error::Result<()> {
    use crate::error::Error;
    let (np, ni) = (circuit.param_len(), circuit.input_len());
    if params.len() < np {
        return Err(Error::LengthMismatch { got: params.len(), expected: np });
    }
    if inputs.len() < ni {
        return Err(Error::LengthMismatch { got: inputs.len(), expected: ni });
    }
    let bad = params[..np].iter().chain(&inputs[..ni]).fold(false, |b, x| b | !x.is_finite());
    if bad {
        return Err(Error::NonFinite);
    }
    Ok(())
}

/// `(−1)^{popcount(j & zmask)}` for every basis index `j < D`, as ±1 (built by doubling: no popcount).
#[inline]
pub(crate) fn parity_signs<T: Real, const D: usize>(zmask: usize) -> [T; D] {
    let mut s = [T::one(); D];
    let mut len = 1;
    while len < D {
        let flip = zmask & len != 0;
        for j in 0..len {
            s[len + j] = if flip { -s[j] } else { s[j] };
        }
        len *= 2;
    }
    s
}

/// `(sin x, cos x)`: for |x| ≤ π/4 (encoded half-angles of tanh and arctan encodings) the fdlibm kernel
/// polynomials that libm's `sincos` evaluates there, without its range reduction; libm elsewhere.
#[inline]
#[allow(clippy::excessive_precision)] // fdlibm's coefficients, as published
pub(crate) fn sin_cos<T: Real>(x: T) -> (T, T) {
    if x.abs() <= T::FRAC_PI_4() {
        sin_cos_kernels(x)
    } else {
        // Large arguments (and NaN) need libm's range reduction.
        x.sin_cos()
    }
}

/// fdlibm's `__sin(x, 0, 0)` and `__cos(x, 0)`, valid for |x| ≤ π/4.
#[inline]
#[allow(clippy::excessive_precision)] // fdlibm's coefficients, as published
pub(crate) fn sin_cos_kernels<T: Real>(x: T) -> (T, T) {
    let z = x * x;
    let w = z * z;
    let r = T::of(8.33333333332248946124e-03)
        + z * (T::of(-1.98412698298579493134e-04) + z * T::of(2.75573137070700676789e-06))
        + z * w * (T::of(-2.50507602534068634195e-08) + z * T::of(1.58969099521155010221e-10));
    let sin = x + z * x * (T::of(-1.66666666666666324348e-01) + z * r);
    let r = z
        * (T::of(4.16666666666666019037e-02)
            + z * (T::of(-1.38888888888741095749e-03) + z * T::of(2.48015872894767294178e-05)))
        + w * w
            * (T::of(-2.75573143513906633035e-07)
                + z * (T::of(2.08757232129817482790e-09) + z * T::of(-1.13596475577881948265e-11)));
    let hz = T::of(0.5) * z;
    let v = T::one() - hz;
    let cos = v + (((T::one() - v) - hz) + z * r);
    (sin, cos)
}

/// `(sin x, cos x)` from the half angle (so that |x/2| ≤ π/4 takes the fast path of [`sin_cos`]).
#[inline]
pub(crate) fn sin_cos_doubled<T: Real>(x: T) -> (T, T) {
    let (s, c) = sin_cos(x * T::of(0.5));
    (T::of(2.0) * s * c, (c - s) * (c + s))
}

/// The Bloch axis of RX/RY/RZ (0/1/2).
#[inline]
pub(crate) fn axis_of(kind: crate::sim::gate::GateKind) -> Option<u8> {
    match kind {
        crate::sim::gate::GateKind::Rx => Some(0),
        crate::sim::gate::GateKind::Ry => Some(1),
        crate::sim::gate::GateKind::Rz => Some(2),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_kernels_are_libms() {
        for i in -2000..=2000 {
            let x = i as f64 * (core::f64::consts::FRAC_PI_4 / 2000.0);
            let (s, c) = sin_cos(x);
            let (ls, lc) = libm::sincos(x);
            assert_eq!((s.to_bits(), c.to_bits()), (ls.to_bits(), lc.to_bits()), "x = {x}");
            let (s2, c2) = sin_cos_doubled(4.0 * x);
            let (ls2, lc2) = libm::sincos(4.0 * x);
            assert!((s2 - ls2).abs() < 4e-16 && (c2 - lc2).abs() < 4e-16, "x = {}", 4.0 * x);
        }
        for x in [1.0f64, -3.0, 10.0, 1e-30, 0.0, -0.0] {
            let (s, c) = sin_cos(x);
            assert_eq!((s, c), libm::sincos(x));
        }
        let (s, c) = sin_cos(0.3f32);
        assert!((s - libm::sinf(0.3)).abs() < 1e-7 && (c - libm::cosf(0.3)).abs() < 1e-7);
    }
}
