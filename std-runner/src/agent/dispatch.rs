//! The const-generic boundary: qubit count and precision choose a monomorphised model
//! (`Vqc<T, 2^n, K, CAP>` or an `Mlp`), which [`with_model`] hands to the chosen algorithm. No other module
//! converts between run-time sizes and the core's const generics.

use super::model_ops::ModelOps;
use super::{Agent, AgentSpec, AlgoSpec};
use crate::bail;
use crate::error::Result;
use crate::model::{ModelSpec, MAX_LAYERS, MAX_VQC_QUBITS, MLP_MAX_INPUTS, MLP_WIDTH};
use crate::spec::Precision;
use decohere_core::{Mlp, MlpShape, Real, Reupload, Vqc};

/// Observation capacity of VQC agents and small MLPs.
const OBS: usize = 16;

/// The algorithm's half of the boundary: a compiled model in, a boxed agent out. One arm per algorithm.
fn with_model<T: Real, Q: ModelOps<T> + 'static, const P: usize, const O: usize>(
    q: Q,
    spec: &AgentSpec,
) -> Result<Box<dyn Agent>> {
    match &spec.algo {
        AlgoSpec::Dqn(cfg) => super::dqn::boxed::<T, Q, P, O>(q, cfg, spec.seed),
    }
}

fn vqc<T: Real, const D: usize, const K: usize, const CAP: usize, const P: usize>(
    spec: &AgentSpec,
) -> Result<Box<dyn Agent>> {
    let ModelSpec::Vqc { layers, encoding, .. } = &spec.model else { unreachable!("dispatched on kind") };
    let shape = Reupload { qubits: spec.inputs, layers: *layers, encoding: *encoding };
    let observables = spec.model.observables(spec.inputs, spec.actions)?;
    let q = Vqc::<T, D, K, CAP>::new(shape, &observables, spec.noise.model::<T>()?, spec.estimator)?;
    with_model::<T, _, P, OBS>(q, spec)
}

fn mlp<T: Real>(spec: &AgentSpec) -> Result<Box<dyn Agent>> {
    let ModelSpec::Mlp { hidden, activation } = &spec.model else { unreachable!("dispatched on kind") };
    let shape = MlpShape {
        inputs: spec.inputs,
        hidden: [hidden[0], hidden.get(1).copied().unwrap_or(0)],
        outputs: spec.actions,
        activation: *activation,
    };
    // Two sizes, so small inputs do not carry a 256-input replay buffer.
    if spec.inputs <= OBS {
        const P: usize = (OBS + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * 8;
        with_model::<T, _, P, OBS>(Mlp::<T, MLP_WIDTH>::new(shape)?, spec)
    } else {
        const P: usize = (MLP_MAX_INPUTS + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * MLP_WIDTH + (MLP_WIDTH + 1) * 8;
        with_model::<T, _, P, MLP_MAX_INPUTS>(Mlp::<T, MLP_MAX_INPUTS>::new(shape)?, spec)
    }
}

/// Gate capacity for `n` qubits and up to [`MAX_LAYERS`] layers: `L·(4n + ring) + 3n`.
const fn gate_capacity(n: usize) -> usize {
    MAX_LAYERS * 5 * n + 3 * n + MAX_LAYERS
}
/// Parameter capacity: `L·n` λ + `(L+1)·3n` θ + up to 8 w.
const fn param_capacity(n: usize) -> usize {
    MAX_LAYERS * n + (MAX_LAYERS + 1) * 3 * n + 8
}

/// Expands to the match over qubit counts: `D = 2^n`, `K` density-matrix checkpoints (fewer for big
/// matrices, trading recomputation for memory).
macro_rules! vqc_dispatch {
    ($T:ty, $spec:expr, $($n:literal => $k:literal),*) => {
        match $spec.inputs {
            $($n => vqc::<$T, { 1 << $n }, $k, { gate_capacity($n) }, { param_capacity($n) }>($spec),)*
            n => bail!("a VQC on {n} qubits is not compiled in: allowed are 1..={MAX_VQC_QUBITS}"),
        }
    };
}

fn vqc_any<T: Real>(spec: &AgentSpec) -> Result<Box<dyn Agent>> {
    vqc_dispatch!(T, spec, 1 => 64, 2 => 64, 3 => 64, 4 => 64, 5 => 64, 6 => 64, 7 => 32, 8 => 16, 9 => 8, 10 => 4)
}

/// Builds the agent a spec describes.
pub fn build(spec: &AgentSpec) -> Result<Box<dyn Agent>> {
    spec.model.validate(spec.inputs, spec.actions)?;
    spec.noise.validate()?;
    match (&spec.model, spec.precision) {
        (ModelSpec::Vqc { .. }, Precision::F64) => vqc_any::<f64>(spec),
        (ModelSpec::Vqc { .. }, Precision::F32) => vqc_any::<f32>(spec),
        (ModelSpec::Mlp { .. }, Precision::F64) => mlp::<f64>(spec),
        (ModelSpec::Mlp { .. }, Precision::F32) => mlp::<f32>(spec),
    }
}
