//! The softmax-PQC policy of Jerbi et al. 2021 and the TensorFlow Quantum REINFORCE tutorial, runner side:
//! the re-uploading circuit with identity encoding of the observation divided by state bounds,
//! `z_a = w_a·⟨O_a⟩` (the tutorial's one observable shared by the actions, weights initialised +1, −1, …);
//! the algorithm's softmax makes it a policy.

use super::capacity::{MAX_DENSITY_QUBITS, MAX_LAYERS, QUANTUM_PARAMS};
use super::qubits::{by_qubits, OBS};
use super::vqc::{parse_observable, VqcParams};
use super::{BuildContext, ModelFamily, ModelFlags, ModelOps, ModelVisitor};
use crate::bail;
use crate::error::Result;
use crate::spec::Precision;
use decohere_core::sim::rng::DefaultRng;
use decohere_core::{
    Encoding, Estimator, Model, NoiseModel, PauliString, Readout, Real, Reupload, ScaledInput, Vqc, VqcShape,
};
use serde::{Deserialize, Serialize};

/// A softmax-PQC's shape: qubits = observation length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftmaxPqcSpec {
    /// Re-uploading layers (the tutorial: 5).
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// One Pauli string per output; empty: the product of Z on every qubit for each (the tutorial's Z0Z1Z2Z3).
    #[serde(default)]
    pub observables: Vec<String>,
    /// The observation is divided by these before encoding (the tutorial's CartPole bounds
    /// [2.4, 2.5, 0.21, 2.5]); empty: not scaled.
    #[serde(default)]
    pub bounds: Vec<f64>,
}

fn default_layers() -> usize {
    5
}

impl Default for SoftmaxPqcSpec {
    /// The tutorial's: 5 layers, the shared all-qubit Z product, no scaling.
    fn default() -> Self {
        SoftmaxPqcSpec { layers: 5, observables: vec![], bounds: vec![] }
    }
}

impl SoftmaxPqcSpec {
    fn observables(&self, qubits: usize, outputs: usize) -> Result<Vec<PauliString>> {
        if self.observables.is_empty() {
            let all = PauliString::z_product(&(0..qubits).collect::<Vec<_>>()).unwrap_or_default();
            return Ok(vec![all; outputs]);
        }
        self.observables.iter().map(|s| parse_observable(s, qubits)).collect()
    }

    fn bounds(&self, qubits: usize) -> Vec<f64> {
        super::bounds::or_ones(&self.bounds, qubits)
    }
}

/// A softmax-PQC's shape as a checkpoint stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftmaxPqcRecord {
    /// Qubits (= observation length).
    pub qubits: usize,
    /// Re-uploading layers.
    pub layers: usize,
    /// One Pauli string per output.
    pub observables: Vec<String>,
    /// The divisors of the observation.
    pub bounds: Vec<f64>,
}

impl SoftmaxPqcRecord {
    fn reupload(&self) -> Reupload {
        Reupload { qubits: self.qubits, layers: self.layers, encoding: Encoding::Identity }
    }
}

impl ModelFamily for SoftmaxPqcSpec {
    type Record = SoftmaxPqcRecord;
    type Params = VqcParams;
    const QUANTUM: bool = true;
    const GROUPS: &'static [&'static str] = &["lambda", "theta", "w"];

    fn default_shape() -> Self {
        SoftmaxPqcSpec::default()
    }

    fn validate(&self, inputs: usize, outputs: usize) -> Result<()> {
        if self.layers == 0 || self.layers > MAX_LAYERS {
            bail!("layers = {} is not allowed: use 1..={MAX_LAYERS}", self.layers);
        }
        super::bounds::check(&self.bounds, inputs)?;
        let obs = self.observables(inputs, outputs)?;
        if obs.len() != outputs {
            bail!("{} observables given for {outputs} outputs: give one per output", obs.len());
        }
        Ok(())
    }

    fn apply_flags(&mut self, flags: &ModelFlags) -> Result<()> {
        flags.refuse_others("softmax-pqc", &["--layers", "--observables", "--bounds"])?;
        if let Some(l) = flags.layers {
            self.layers = l;
        }
        if let Some(o) = &flags.observables {
            self.observables = o.clone();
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

    fn record(&self, inputs: usize, outputs: usize) -> Result<SoftmaxPqcRecord> {
        let observables = self.observables(inputs, outputs)?.iter().map(|p| p.to_string()).collect();
        Ok(SoftmaxPqcRecord { qubits: inputs, layers: self.layers, observables, bounds: self.bounds(inputs) })
    }

    fn from_record(r: &SoftmaxPqcRecord) -> (Self, usize, usize) {
        let spec = SoftmaxPqcSpec { layers: r.layers, observables: r.observables.clone(), bounds: r.bounds.clone() };
        (spec, r.qubits, r.observables.len())
    }

    fn params_record(r: &SoftmaxPqcRecord, flat: &[f64]) -> VqcParams {
        VqcParams::from_flat(&r.reupload(), r.observables.len(), flat)
    }

    fn flatten(r: &SoftmaxPqcRecord, p: &VqcParams) -> Result<Vec<f64>> {
        p.flatten(&r.reupload(), r.observables.len())
    }
}

/// Gate capacity: the re-uploading circuit's, `L·(4n + ring) + 3n`.
const fn gate_capacity(n: usize) -> usize {
    MAX_LAYERS * 5 * n + 3 * n + MAX_LAYERS
}
/// Parameter capacity: λ, θ and up to 16 w.
const fn param_capacity(n: usize) -> usize {
    MAX_LAYERS * n + (MAX_LAYERS + 1) * 3 * n + 16
}
const _: () = assert!(param_capacity(MAX_DENSITY_QUBITS) <= QUANTUM_PARAMS);

/// The compiled model: the VQC behind the input scaling.
type Compiled<T, const D: usize, const K: usize, const CAP: usize> = ScaledInput<T, Vqc<T, D, K, CAP>>;

// One frame per size: see `by_qubits!` for why this must not be inlined.
#[inline(never)]
fn compiled<T: Real, V: ModelVisitor, const D: usize, const K: usize, const CAP: usize>(
    spec: &SoftmaxPqcSpec,
    ctx: &BuildContext<'_>,
    visitor: V,
) -> Result<V::Output> {
    let shape = VqcShape::from(Reupload { qubits: ctx.inputs, layers: spec.layers, encoding: Encoding::Identity });
    let observables = spec.observables(ctx.inputs, ctx.outputs)?;
    let vqc = Vqc::<T, D, K, CAP>::with_circuit(
        shape,
        Readout::Weighted,
        &observables,
        ctx.noise.model::<T>()?,
        ctx.estimator,
    )?;
    let bounds: Vec<T> = spec.bounds(ctx.inputs).iter().map(|&b| T::of(b)).collect();
    let q: Compiled<T, D, K, CAP> = ScaledInput::new(vqc, &bounds)?;
    visitor.visit::<T, _, QUANTUM_PARAMS, OBS>(q)
}

fn by_qubits<T: Real, V: ModelVisitor>(spec: &SoftmaxPqcSpec, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output> {
    by_qubits!(compiled::<T, V>, spec, ctx, visitor, gate_capacity)
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize> ModelOps<T> for Compiled<T, D, K, CAP> {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        Ok(self.inner_mut().set_noise(noise)?)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        Ok(self.inner_mut().set_estimator(estimator)?)
    }
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        let scaled = super::bounds::scale(obs, self.bounds())?;
        let mut out = vec![T::zero(); self.output_len()];
        self.inner_mut().expectations(params, &scaled, &mut out, rng)?;
        Ok(Some(out))
    }
}
