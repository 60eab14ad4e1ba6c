//! The run-time qubit count → `D = 2^n` dispatch that every quantum model kind shares: [`by_qubits!`]
//! expands to the match over the sizes compiled in, with `K` density-matrix checkpoints (fewer for big
//! matrices, trading recomputation for memory) and the kind's own gate and parameter capacities.

/// Observation capacity of quantum-model agents: at most [`MAX_VQC_QUBITS`](super::MAX_VQC_QUBITS) values.
pub const OBS: usize = 16;

/// `by_qubits!(compiled::<T, V>, spec, ctx, visitor, gate_capacity)` calls
/// `compiled::<T, V, { 1 << n }, K, { gate_capacity(n) }>(spec, ctx, visitor)` for `n = ctx.inputs` in
/// `1..=MAX_DENSITY_QUBITS`, or fails naming the allowed qubit counts. Every size hands its model on with
/// the one parameter capacity [`QUANTUM_PARAMS`](super::capacity::QUANTUM_PARAMS).
///
/// `by_qubits!(compiled::<T, V>, spec, ctx, visitor, gate_capacity, statevector)` also compiles the
/// statevector-only sizes up to [`MAX_VQC_QUBITS`](super::MAX_VQC_QUBITS): `compiled` then takes a sixth
/// parameter, the density-matrix dimension `R` (`D` through 10 qubits, 2 past them). Their `K` is 4: it
/// sizes only the compiled statevector tape's checkpoints there, each one statevector (1 MiB at 16 qubits).
/// Each size costs build time (its engines are monomorphised once per precision; the algorithms are not,
/// they learn a boxed model), so only the kinds that can use the big sizes ask for them.
///
/// Each `compiled` must be `#[inline(never)]`. Its model lives inline on the stack until it is boxed (a
/// 10-qubit density-matrix model is tens of MiB), and if the ten arms are inlined into one function LLVM
/// gives every arm's model its own stack slot: the frame becomes the sum of all sizes, and with both
/// precisions inlined into the kind's `build` it overflowed even the 768 MiB agent stack. That happened
/// only in a non-incremental build (fewer, larger codegen units inline more), so it depends on build
/// settings, not on the code path taken; one frame per size bounds it by the largest model.
macro_rules! by_qubits {
    ($compiled:ident::<$T:ty, $V:ty>, $spec:expr, $ctx:expr, $visitor:expr, $gates:ident $(, $statevector:ident)?) => {
        $crate::model::qubits::by_qubits!(@arms ($compiled, $T, $V, $spec, $ctx, $visitor, $gates) [$($statevector)?]
            density: 1 => 64, 2 => 64, 3 => 64, 4 => 64;
            big: 5 => 64, 6 => 64, 7 => 32, 8 => 16, 9 => 8, 10 => 4;
            statevector: 11, 12, 13, 14, 15, 16)
    };
    (@arms ($compiled:ident, $T:ty, $V:ty, $spec:expr, $ctx:expr, $visitor:expr, $gates:ident) []
        density: $($n:literal => $k:literal),*; big: $($b:literal => $bk:literal),*; statevector: $($m:literal),*) => {
        match $ctx.inputs {
            $($n => $compiled::<$T, $V, { 1 << $n }, $k, { $gates($n) }>($spec, $ctx, $visitor),)*
            $(#[cfg(not(any(test, decohere_small_models)))]
            $b => $compiled::<$T, $V, { 1 << $b }, $bk, { $gates($b) }>($spec, $ctx, $visitor),)*
            n => $crate::bail!(
                "a quantum model on {n} qubits is not compiled in: allowed are 1..={}",
                $crate::model::qubits::compiled_in($crate::model::MAX_DENSITY_QUBITS)
            ),
        }
    };
    (@arms ($compiled:ident, $T:ty, $V:ty, $spec:expr, $ctx:expr, $visitor:expr, $gates:ident) [statevector]
        density: $($n:literal => $k:literal),*; big: $($b:literal => $bk:literal),*; statevector: $($m:literal),*) => {
        match $ctx.inputs {
            $($n => $compiled::<$T, $V, { 1 << $n }, $k, { $gates($n) }, { 1 << $n }>($spec, $ctx, $visitor),)*
            $(#[cfg(not(any(test, decohere_small_models)))]
            $b => $compiled::<$T, $V, { 1 << $b }, $bk, { $gates($b) }, { 1 << $b }>($spec, $ctx, $visitor),)*
            $(#[cfg(not(any(test, decohere_small_models)))]
            $m => $compiled::<$T, $V, { 1 << $m }, 4, { $gates($m) }, 2>($spec, $ctx, $visitor),)*
            n => $crate::bail!(
                "a quantum model on {n} qubits is not compiled in: allowed are 1..={}",
                $crate::model::qubits::compiled_in($crate::model::MAX_VQC_QUBITS)
            ),
        }
    };
}
pub(crate) use by_qubits;

/// The most qubits of the small-models build (below).
pub(crate) const SMALL_MODELS_QUBITS: usize = 4;

/// The largest qubit count compiled in, for a kind whose full builds go to `max`.
///
/// A build with `--cfg decohere_small_models` (and the runner's own unit-test build) compiles every quantum
/// kind for 1–4 qubits only. Each size's engines are monomorphised per kind and precision, and the sizes
/// past four are most of the runner's build time; builds that only run small circuits use this: the unit
/// tests (their bigger models are in `std-runner/tests/`, which link the full library), the aarch64
/// same-bits check (`tests/aarch64/run.sh`, whose runs are all 3–4 qubits) and the parser fuzz target
/// (`.ci/fuzz.sh`, which builds no model). Released binaries and the Python package never set it.
pub(crate) const fn compiled_in(max: usize) -> usize {
    if cfg!(any(test, decohere_small_models)) {
        SMALL_MODELS_QUBITS
    } else {
        max
    }
}

#[cfg(test)]
mod tests {
    use crate::model::{BuildContext, ModelSpec};
    use crate::spec::{NoiseSpec, Precision};
    use decohere_core::Estimator;

    /// The unit-test build's arms and `compiled_in` agree: the largest small size builds, the next is refused
    /// naming it.
    #[test]
    fn the_small_build_stops_where_it_says() {
        let ctx = |inputs| BuildContext {
            inputs,
            outputs: 2,
            critic: false,
            noise: &NoiseSpec::NONE,
            estimator: Estimator::Exact,
            precision: Precision::F64,
        };
        let n = super::SMALL_MODELS_QUBITS;
        assert!(crate::agent::with_agent_stack(move || ModelSpec::vqc().build_boxed(&ctx(n)).is_ok()));
        let e = crate::agent::with_agent_stack(move || ModelSpec::vqc().build_boxed(&ctx(n + 1)).err()).unwrap();
        assert!(e.0.contains(&format!("{} qubits is not compiled in: allowed are 1..={n}", n + 1)), "{e}");
    }
}
