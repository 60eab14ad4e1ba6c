//! The re-uploading VQC (seed 003, the TFQ tutorial), runner side: its shape, flags, the qubit-count
//! dispatch to `Vqc<T, 2^n, K, CAP, R>` (statevector only, `R = 2`, past 10 qubits), and its checkpoint
//! arrays.

use super::capacity::{MAX_DENSITY_QUBITS, MAX_LAYERS, MAX_VQC_QUBITS, QUANTUM_PARAMS};
use super::qubits::{by_qubits, OBS};
use super::{BuildContext, ModelFamily, ModelFlags, ModelOps, ModelVisitor};
use crate::bail;
use crate::error::{CliError, Result};
use crate::spec::Precision;
use decohere_core::sim::rng::DefaultRng;
use decohere_core::{Encoding, Estimator, Model, NoiseModel, PauliString, Real, Reupload, Vqc};
use serde::{Deserialize, Serialize};

/// A VQC's shape as a user writes it: qubits = observation length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VqcSpec {
    /// Re-uploading layers L (seed 003: 5).
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// Input squashing.
    #[serde(default)]
    pub encoding: Encoding,
    /// One Pauli string per action; empty picks the default for the environment's shape.
    #[serde(default)]
    pub observables: Vec<String>,
}

fn default_layers() -> usize {
    5
}

impl Default for VqcSpec {
    /// Seed 003's VQC: 5 layers, tanh, default observables.
    fn default() -> Self {
        VqcSpec { layers: 5, encoding: Encoding::Tanh, observables: vec![] }
    }
}

impl VqcSpec {
    /// The observables: as given, or the default — Z-products over equal groups of qubits when the qubits
    /// split evenly into one group per action (CartPole: Z0Z1, Z2Z3; Acrobot: Z0Z1, Z2Z3, Z4Z5), otherwise
    /// Z on qubit a for action a (FrozenLake and GridWorlds: Z0…Z3).
    pub fn observables(&self, qubits: usize, actions: usize) -> Result<Vec<PauliString>> {
        if !self.observables.is_empty() {
            return self.observables.iter().map(|s| parse_observable(s, qubits)).collect();
        }
        if actions == 0 || actions > qubits {
            bail!(
                "{actions} outputs (one per action, plus a value for an actor-critic) on {qubits} qubits: give the \
                 observables explicitly, one per output"
            );
        }
        let group = qubits / actions;
        if qubits.is_multiple_of(actions) && group > 1 {
            Ok((0..actions)
                .map(|a| PauliString::z_product(&(a * group..(a + 1) * group).collect::<Vec<_>>()).unwrap_or_default())
                .collect())
        } else {
            Ok((0..actions).map(PauliString::z).collect())
        }
    }
}

/// Parses one observable for a circuit on `qubits` qubits, naming a bad one.
pub(super) fn parse_observable(s: &str, qubits: usize) -> Result<PauliString> {
    let p = PauliString::parse(s).map_err(|_| {
        CliError(format!(
            "observable '{s}' is not a Pauli string: write letters X, Y, Z each followed by a qubit index, e.g. Z0Z1"
        ))
    })?;
    if p.min_qubits() > qubits {
        bail!("observable '{s}' names qubit {} but the circuit has {qubits} qubits", p.min_qubits() - 1);
    }
    Ok(p)
}

/// A VQC's shape as a checkpoint stores it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VqcRecord {
    /// Qubits (= observation length).
    pub qubits: usize,
    /// Re-uploading layers.
    pub layers: usize,
    /// Input squashing.
    pub encoding: Encoding,
    /// One Pauli string per action.
    pub observables: Vec<String>,
}

/// VQC parameters in the tutorial's shapes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VqcParams {
    /// θ[layer][qubit] = [rx, ry, rz], L+1 layers.
    pub theta: Vec<Vec<[f64; 3]>>,
    /// λ[layer][qubit], L layers.
    pub lambda: Vec<Vec<f64>>,
    /// w[action].
    pub w: Vec<f64>,
}

impl ModelFamily for VqcSpec {
    type Record = VqcRecord;
    type Params = VqcParams;
    const QUANTUM: bool = true;
    const GROUPS: &'static [&'static str] = &["lambda", "theta", "w"];

    fn default_shape() -> Self {
        VqcSpec::default()
    }

    fn validate(&self, inputs: usize, outputs: usize) -> Result<()> {
        let layers = self.layers;
        if layers == 0 || layers > MAX_LAYERS {
            bail!("layers = {layers} is not allowed: use 1..={MAX_LAYERS}");
        }
        if !(1..=MAX_VQC_QUBITS).contains(&inputs) {
            bail!(
                "a VQC needs one qubit per observation value: {inputs} qubits asked for, 1..={MAX_VQC_QUBITS} are compiled in \
                 (past {MAX_DENSITY_QUBITS} statevector only: noiseless, or noisy by trajectories)"
            );
        }
        let obs = self.observables(inputs, outputs)?;
        if obs.len() != outputs {
            bail!(
                "{} observables given for {outputs} outputs: give one per output (action, and a critic's value)",
                obs.len()
            );
        }
        Ok(())
    }

    fn apply_flags(&mut self, flags: &ModelFlags) -> Result<()> {
        flags.refuse_others("vqc", &["--layers", "--encoding", "--observables"])?;
        if let Some(l) = flags.layers {
            self.layers = l;
        }
        if let Some(e) = &flags.encoding {
            self.encoding = Encoding::parse(e)
                .ok_or_else(|| CliError(format!("unknown encoding '{e}': allowed are tanh, arctan, identity")))?;
        }
        if let Some(o) = &flags.observables {
            self.observables = o.clone();
        }
        Ok(())
    }

    fn build<V: ModelVisitor>(&self, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output> {
        match ctx.precision {
            Precision::F64 => by_qubits::<f64, V>(self, ctx, visitor),
            Precision::F32 => by_qubits::<f32, V>(self, ctx, visitor),
        }
    }

    fn record(&self, inputs: usize, outputs: usize) -> Result<VqcRecord> {
        let observables = self.observables(inputs, outputs)?.iter().map(|p| p.to_string()).collect();
        Ok(VqcRecord { qubits: inputs, layers: self.layers, encoding: self.encoding, observables })
    }

    fn from_record(r: &VqcRecord) -> (Self, usize, usize) {
        let spec = VqcSpec { layers: r.layers, encoding: r.encoding, observables: r.observables.clone() };
        (spec, r.qubits, r.observables.len())
    }

    fn params_record(r: &VqcRecord, flat: &[f64]) -> VqcParams {
        VqcParams::from_flat(&r.reupload(), r.observables.len(), flat)
    }

    fn flatten(r: &VqcRecord, p: &VqcParams) -> Result<Vec<f64>> {
        p.flatten(&r.reupload(), r.observables.len())
    }
}

impl VqcRecord {
    fn reupload(&self) -> Reupload {
        Reupload { qubits: self.qubits, layers: self.layers, encoding: self.encoding }
    }
}

impl VqcParams {
    /// The named arrays of a re-uploading circuit with `w` output weights, from the core's flat layout.
    pub fn from_flat(shape: &Reupload, w: usize, flat: &[f64]) -> Self {
        let (n, l) = (shape.qubits, shape.layers);
        VqcParams {
            lambda: (0..l).map(|li| (0..n).map(|q| flat[shape.lambda_index(li, q)]).collect()).collect(),
            theta: (0..=l)
                .map(|li| (0..n).map(|q| [0, 1, 2].map(|k| flat[shape.theta_index(li, q, k)])).collect())
                .collect(),
            w: flat[shape.param_len()..shape.param_len() + w].to_vec(),
        }
    }

    /// The core's flat layout, after checking every array against the shape and `w` weights.
    pub fn flatten(&self, shape: &Reupload, w: usize) -> Result<Vec<f64>> {
        let (n, l) = (shape.qubits, shape.layers);
        if n == 0 || l == 0 {
            bail!("checkpoint model has qubits = {n}, layers = {l}: both must be at least 1");
        }
        if self.lambda.len() != l || self.lambda.iter().any(|row| row.len() != n) {
            bail!("checkpoint params.lambda must be {l} layers × {n} qubits");
        }
        if self.theta.len() != l + 1 || self.theta.iter().any(|row| row.len() != n) {
            bail!("checkpoint params.theta must be {} layers × {n} qubits × 3", l + 1);
        }
        if self.w.len() != w {
            bail!("checkpoint params.w has {} entries for {w} observables", self.w.len());
        }
        let mut flat: Vec<f64> = self.lambda.iter().flatten().copied().collect();
        flat.extend(self.theta.iter().flatten().flatten());
        flat.extend(&self.w);
        Ok(flat)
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
const _: () = assert!(param_capacity(MAX_VQC_QUBITS) <= QUANTUM_PARAMS);
// One frame per size: see `by_qubits!` for why this must not be inlined.
#[inline(never)]
fn compiled<T: Real, V: ModelVisitor, const D: usize, const K: usize, const CAP: usize, const R: usize>(
    spec: &VqcSpec,
    ctx: &BuildContext<'_>,
    visitor: V,
) -> Result<V::Output> {
    let shape = Reupload { qubits: ctx.inputs, layers: spec.layers, encoding: spec.encoding };
    let observables = spec.observables(ctx.inputs, ctx.outputs)?;
    let q = Vqc::<T, D, K, CAP, R>::new(shape, &observables, ctx.noise.model::<T>()?, ctx.estimator)?;
    visitor.visit::<T, _, QUANTUM_PARAMS, OBS>(q)
}

/// Every size through [`MAX_VQC_QUBITS`]: statevector only past [`MAX_DENSITY_QUBITS`].
fn by_qubits<T: Real, V: ModelVisitor>(spec: &VqcSpec, ctx: &BuildContext<'_>, visitor: V) -> Result<V::Output> {
    by_qubits!(compiled::<T, V>, spec, ctx, visitor, gate_capacity, statevector)
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const R: usize> ModelOps<T> for Vqc<T, D, K, CAP, R> {
    fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        Ok(Vqc::set_noise(self, noise)?)
    }
    fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        Ok(Vqc::set_estimator(self, estimator)?)
    }
    fn expectations(&mut self, params: &[T], obs: &[T], rng: &mut DefaultRng) -> Result<Option<Vec<T>>> {
        let mut out = vec![T::zero(); self.output_len()];
        Vqc::expectations(self, params, obs, &mut out, rng)?;
        Ok(Some(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_observables_follow_seed_003() {
        let s = |v: Vec<PauliString>| v.iter().map(|p| p.to_string()).collect::<Vec<_>>();
        let d = VqcSpec::default();
        assert_eq!(s(d.observables(4, 2).unwrap()), ["Z0Z1", "Z2Z3"]);
        assert_eq!(s(d.observables(4, 4).unwrap()), ["Z0", "Z1", "Z2", "Z3"]);
        assert_eq!(s(d.observables(6, 3).unwrap()), ["Z0Z1", "Z2Z3", "Z4Z5"]);
        assert_eq!(s(d.observables(7, 4).unwrap()), ["Z0", "Z1", "Z2", "Z3"]);
    }

    #[test]
    fn bad_shapes_are_named() {
        let e = VqcSpec { layers: 0, ..VqcSpec::default() }.validate(4, 2).unwrap_err();
        assert!(e.0.contains("layers = 0"), "{e}");
        let e = VqcSpec::default().validate(64, 4).unwrap_err();
        assert!(e.0.contains("64 qubits"), "{e}");
        let e = VqcSpec { observables: vec!["Q1".into()], ..VqcSpec::default() }.validate(4, 1).unwrap_err();
        assert!(e.0.contains("'Q1'"), "{e}");
        let flags = ModelFlags { hidden: Some(vec![3]), ..ModelFlags::default() };
        let e = VqcSpec::default().apply_flags(&flags).unwrap_err();
        assert_eq!(e.0, "--hidden does not apply to --model vqc: its flags are --layers, --encoding, --observables");
    }
}
