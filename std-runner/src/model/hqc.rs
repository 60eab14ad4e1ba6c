//! Seed 002's hybrid quantum model (HQC), runner side: per layer `RX(λ·s)` encoding, a trainable CZ
//! (`CPhase(φ)`) on every pair of qubits and `RX RY RZ`; the `⟨Z_i⟩` of every qubit feed a dense head (Keras's
//! Glorot-uniform init, zero bias) whose outputs are the policy's preferences and, for an actor-critic, the
//! value (its own Glorot row, as a separate Keras layer). Seed 002: 4 qubits, 7 layers, 164 parameters for
//! REINFORCE, 169 with the value head.

use super::capacity::{MAX_DENSITY_QUBITS, MAX_LAYERS, QUANTUM_PARAMS};
use super::qubits::{by_qubits, OBS};
use super::{BuildContext, ModelFamily, ModelFlags, ModelOps, ModelVisitor};
use crate::bail;
use crate::error::Result;
use crate::spec::Precision;
use decohere_core::sim::rng::DefaultRng;
use decohere_core::{
    DenseHead, Estimator, Hqc, Model, NoiseModel, PauliString, Readout, Real, ScaledInput, Vqc, VqcShape,
};
use serde::{Deserialize, Serialize};

/// An HQC's shape: qubits = observation length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HqcSpec {
    /// Layers (seed 002: 7).
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// The observation is divided by these before encoding; empty: not scaled.
    #[serde(default)]
    pub bounds: Vec<f64>,
}

fn default_layers() -> usize {
    7
}

impl Default for HqcSpec {
    /// Seed 002's: 7 layers, no scaling.
    fn default() -> Self {
        HqcSpec { layers: 7, bounds: vec![] }
    }
}

/// An HQC's shape as a checkpoint stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HqcRecord {
    /// Qubits (= observation length).
    pub qubits: usize,
    /// Layers.
    pub layers: usize,
    /// Outputs of the dense head (actions, then a critic's value).
    pub outputs: usize,
    /// The divisors of the observation.
    pub bounds: Vec<f64>,
}

/// HQC parameters in the circuit's and the head's shapes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HqcParams {
    /// λ[layer][qubit].
    pub lambda: Vec<Vec<f64>>,
    /// φ[layer][pair], pairs in the order (0,1), (0,2), …, (n−2, n−1).
    pub phi: Vec<Vec<f64>>,
    /// θ[layer][qubit] = [rx, ry, rz].
    pub theta: Vec<Vec<[f64; 3]>>,
    /// The dense head on ⟨Z_0⟩ … ⟨Z_{n−1}⟩.
    pub head: super::mlp::DenseLayer,
}

impl HqcRecord {
    fn circuit(&self) -> Hqc {
        Hqc { qubits: self.qubits, layers: self.layers }
    }
}

impl ModelFamily for HqcSpec {
    type Record = HqcRecord;
    type Params = HqcParams;
    const QUANTUM: bool = true;
    const GROUPS: &'static [&'static str] = &["lambda", "phi", "theta", "head"];

    fn default_shape() -> Self {
        HqcSpec::default()
    }

    fn validate(&self, inputs: usize, outputs: usize) -> Result<()> {
        if self.layers == 0 || self.layers > MAX_LAYERS {
            bail!("layers = {} is not allowed: use 1..={MAX_LAYERS}", self.layers);
        }
        if !(1..=MAX_DENSITY_QUBITS).contains(&inputs) {
            bail!("an HQC needs one qubit per observation value: {inputs} asked for, 1..={MAX_DENSITY_QUBITS} are compiled in");
        }
        super::bounds::check(&self.bounds, inputs)?;
        if outputs == 0 || outputs > 16 {
            bail!("{outputs} outputs: the HQC's head has 1..=16");
        }
        Ok(())
    }

    fn apply_flags(&mut self, flags: &ModelFlags) -> Result<()> {
        flags.refuse_others("hqc", &["--layers", "--bounds"])?;
        if let Some(l) = flags.layers {
            self.layers = l;
        }
        if let Some(b) = &flags.bounds {
            self.bounds = b.clone();
        }
        Ok(())
    }

    fn build<V: ModelVisitor>(&self, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output> {
        match ctx.precision {
            Precision::F64 => by_qubits::<f64, V>(self, ctx, visitor),
            Precision::F32 => by_qubits::<f32, V>(self, ctx, visitor),
        }
    }

    fn record(&self, inputs: usize, outputs: usize) -> Result<HqcRecord> {
        Ok(HqcRecord {
            qubits: inputs,
            layers: self.layers,
            outputs,
            bounds: super::bounds::or_ones(&self.bounds, inputs),
        })
    }

    fn from_record(r: &HqcRecord) -> (Self, usize, usize) {
        (HqcSpec { layers: r.layers, bounds: r.bounds.clone() }, r.qubits, r.outputs)
    }

    fn params_record(r: &HqcRecord, flat: &[f64]) -> HqcParams {
        let c = r.circuit();
        let (n, l, pairs) = (c.qubits, c.layers, c.pair_count());
        let off = c.param_len();
        HqcParams {
            lambda: (0..l).map(|li| (0..n).map(|q| flat[c.lambda_index(li, q)]).collect()).collect(),
            phi: (0..l).map(|li| (0..pairs).map(|k| flat[c.phi_index(li, k)]).collect()).collect(),
            theta: (0..l)
                .map(|li| (0..n).map(|q| [0, 1, 2].map(|k| flat[c.theta_index(li, q, k)])).collect())
                .collect(),
            head: super::mlp::DenseLayer {
                weights: (0..r.outputs).map(|o| flat[off + o * n..off + (o + 1) * n].to_vec()).collect(),
                bias: flat[off + r.outputs * n..off + r.outputs * (n + 1)].to_vec(),
            },
        }
    }

    fn flatten(r: &HqcRecord, p: &HqcParams) -> Result<Vec<f64>> {
        let c = r.circuit();
        let (n, l, pairs) = (c.qubits, c.layers, c.pair_count());
        if n == 0 || l == 0 {
            bail!("checkpoint model has qubits = {n}, layers = {l}: both must be at least 1");
        }
        if p.lambda.len() != l || p.lambda.iter().any(|row| row.len() != n) {
            bail!("checkpoint params.lambda must be {l} layers × {n} qubits");
        }
        if p.phi.len() != l || p.phi.iter().any(|row| row.len() != pairs) {
            bail!("checkpoint params.phi must be {l} layers × {pairs} pairs");
        }
        if p.theta.len() != l || p.theta.iter().any(|row| row.len() != n) {
            bail!("checkpoint params.theta must be {l} layers × {n} qubits × 3");
        }
        if p.head.weights.len() != r.outputs
            || p.head.weights.iter().any(|row| row.len() != n)
            || p.head.bias.len() != r.outputs
        {
            bail!("checkpoint params.head must have weights {} × {n} and bias {}", r.outputs, r.outputs);
        }
        let mut flat = vec![0.0; c.param_len()];
        for li in 0..l {
            for q in 0..n {
                flat[c.lambda_index(li, q)] = p.lambda[li][q];
                for k in 0..3 {
                    flat[c.theta_index(li, q, k)] = p.theta[li][q][k];
                }
            }
            for k in 0..pairs {
                flat[c.phi_index(li, k)] = p.phi[li][k];
            }
        }
        flat.extend(p.head.weights.iter().flatten());
        flat.extend(&p.head.bias);
        Ok(flat)
    }
}

/// Gate capacity: `L·(4n + n(n−1)/2)`.
const fn gate_capacity(n: usize) -> usize {
    MAX_LAYERS * (4 * n + n * (n - 1) / 2)
}
/// Parameter capacity: λ, φ, θ and a head of up to 16 outputs.
const fn param_capacity(n: usize) -> usize {
    MAX_LAYERS * (4 * n + n * (n - 1) / 2) + 16 * (n + 1)
}
const _: () = assert!(param_capacity(MAX_DENSITY_QUBITS) <= QUANTUM_PARAMS);

/// The compiled model: the head on the raw ⟨Z_i⟩, behind the input scaling.
type Compiled<T, const D: usize, const K: usize, const CAP: usize> = ScaledInput<T, DenseHead<Vqc<T, D, K, CAP>>>;

// One frame per size: see `by_qubits!` for why this must not be inlined.
#[inline(never)]
fn compiled<T: Real, V: ModelVisitor, const D: usize, const K: usize, const CAP: usize>(
    spec: &HqcSpec,
    ctx: &BuildContext<'_>,
    visitor: V,
) -> Result<V::Output> {
    let n = ctx.inputs;
    let shape = VqcShape::from(Hqc { qubits: n, layers: spec.layers });
    let observables: Vec<PauliString> = (0..n).map(PauliString::z).collect();
    let vqc =
        Vqc::<T, D, K, CAP>::with_circuit(shape, Readout::Raw, &observables, ctx.noise.model::<T>()?, ctx.estimator)?;
    let head = if ctx.critic {
        DenseHead::actor_critic::<T>(vqc, ctx.outputs - 1)?
    } else {
        DenseHead::new::<T>(vqc, ctx.outputs)?
    };
    let bounds: Vec<T> = super::bounds::or_ones(&spec.bounds, n).iter().map(|&b| T::of(b)).collect();
    let q: Compiled<T, D, K, CAP> = ScaledInput::new(head, &bounds)?;
    visitor.visit::<T, _, QUANTUM_PARAMS, OBS>(q)
}

fn by_qubits<T: Real, V: ModelVisitor>(spec: &HqcSpec, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output> {
    by_qubits!(compiled::<T, V>, spec, ctx, visitor, gate_capacity)
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> ModelOps<T> for Compiled<T, D, K, CAP> {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        Ok(self.inner_mut().inner_mut().set_noise(noise)?)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        Ok(self.inner_mut().inner_mut().set_estimator(estimator)?)
    }
    /// The ⟨Z_i⟩ the head reads.
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        let scaled = super::bounds::scale(obs, self.bounds())?;
        let vqc = self.inner_mut().inner_mut();
        let mut out = vec![T::zero(); vqc.output_len()];
        let circuit_params = &params[..vqc.param_len()];
        vqc.expectations(circuit_params, &scaled, &mut out, rng)?;
        Ok(Some(out))
    }
}

#[cfg(test)]
mod tests {
    use crate::agent::{build, with_agent_stack, AgentSpec, AlgoSpec};
    use crate::model::ModelSpec;
    use crate::spec::{NoiseSpec, Precision};

    /// Seed 002's parameter counts: 164 for REINFORCE, 169 with the value head.
    #[test]
    fn seed_002_parameter_counts() {
        with_agent_stack(|| {
            for (algo, count) in [
                (AlgoSpec::Reinforce(decohere_core::ReinforceConfig::SEED002_QUANTUM), 164),
                (AlgoSpec::A2c(decohere_core::A2cConfig::SEED002_QUANTUM), 169),
                (AlgoSpec::Ppo(decohere_core::PpoConfig::SEED002_QUANTUM), 169),
            ] {
                let spec = AgentSpec {
                    algo,
                    model: ModelSpec::Hqc(super::HqcSpec::default()),
                    inputs: 4,
                    action_space: crate::envs::ActionSpace::Discrete(2),
                    noise: NoiseSpec::NONE,
                    estimator: decohere_core::Estimator::Exact,
                    precision: Precision::F64,
                    seed: 0,
                };
                assert_eq!(build(&spec).unwrap().param_len(), count);
            }
        });
    }
}
