//! The simulator from Python: a compiled model (the re-uploading VQC, the softmax-PQC, the HQC or an MLP)
//! under a noise model and an estimator, with batched outputs, expectations and vector-Jacobian products —
//! the same core calls the agents make, exact through noise for the `exact` estimator.

use crate::errors::{bad, internal, OrValueError};
use crate::worker::Worker;
use decohere::error::Result;
use decohere::model::{BoxedModel, BuildContext, ModelOps, ModelSpec};
use decohere::spec::{EstimatorSpec, NoiseSpec, Precision};
use decohere_core::sim::rng::{seeded, DefaultRng};
use decohere_core::Real;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// A compiled model at the f64 boundary.
trait DynModel: Send {
    fn init(&mut self, seed: u64) -> Result<Vec<f64>>;
    fn forward(&mut self, params: &[f64], obs: &[f64], count: usize) -> Result<Vec<f64>>;
    fn expectations(&mut self, params: &[f64], obs: &[f64], count: usize) -> Result<Option<Vec<f64>>>;
    fn vjp(&mut self, params: &[f64], obs: &[f64], count: usize, dout: &[f64]) -> Result<Vec<f64>>;
    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()>;
    fn set_estimator(&mut self, estimator: EstimatorSpec) -> Result<()>;
    fn shape(&self) -> (usize, usize, usize, Vec<(String, usize, usize)>);
}

/// A model of scalar `T`: values are rounded to `T` on the way in and widened exactly on the way out.
struct Compiled<T: Real, Q: ModelOps<T>> {
    model: Q,
    rng: DefaultRng,
    _scalar: core::marker::PhantomData<T>,
}

fn narrow<T: Real>(x: &[f64]) -> Vec<T> {
    x.iter().map(|&v| T::of(v)).collect()
}

fn widen<T: Real>(x: &[T]) -> Vec<f64> {
    x.iter().map(|v| v.as_f64()).collect()
}

impl<T: Real, Q: ModelOps<T>> DynModel for Compiled<T, Q> {
    fn init(&mut self, seed: u64) -> Result<Vec<f64>> {
        let mut p = vec![T::zero(); self.model.param_len()];
        self.model.init(&mut p, &mut seeded(seed))?;
        Ok(widen(&p))
    }

    fn forward(&mut self, params: &[f64], obs: &[f64], count: usize) -> Result<Vec<f64>> {
        let mut out = vec![T::zero(); count * self.model.output_len()];
        self.model.forward_batch(&narrow(params), &narrow(obs), count, &mut out, &mut self.rng)?;
        Ok(widen(&out))
    }

    fn expectations(&mut self, params: &[f64], obs: &[f64], count: usize) -> Result<Option<Vec<f64>>> {
        let (p, d) = (narrow::<T>(params), self.model.input_len());
        let mut all = Vec::new();
        for row in obs.chunks(d).take(count) {
            match self.model.expectations(&p, &narrow(row), &mut self.rng)? {
                Some(e) => all.extend(widen(&e)),
                None => return Ok(None),
            }
        }
        Ok(Some(all))
    }

    fn vjp(&mut self, params: &[f64], obs: &[f64], count: usize, dout: &[f64]) -> Result<Vec<f64>> {
        let k = self.model.output_len();
        let d = narrow::<T>(dout);
        let mut out = vec![T::zero(); count * k];
        let mut grad = vec![T::zero(); self.model.param_len()];
        let mut seed_grad = |i: usize, _out: &[T], g: &mut [T]| g.copy_from_slice(&d[i * k..(i + 1) * k]);
        self.model.forward_vjp_batch(
            &narrow(params),
            &narrow(obs),
            count,
            &mut out,
            &mut seed_grad,
            &mut grad,
            &mut self.rng,
        )?;
        Ok(widen(&grad))
    }

    fn set_noise(&mut self, noise: &NoiseSpec) -> Result<()> {
        self.model.set_noise(noise.model::<T>()?)
    }

    fn set_estimator(&mut self, estimator: EstimatorSpec) -> Result<()> {
        self.model.set_estimator(estimator.0)
    }

    fn shape(&self) -> (usize, usize, usize, Vec<(String, usize, usize)>) {
        let groups = self.model.groups().iter().map(|g| (g.name.to_string(), g.start, g.end)).collect();
        (self.model.input_len(), self.model.output_len(), self.model.param_len(), groups)
    }
}

/// Wraps the registry's boxed model (built inside the runner crate: a visitor here would compile every
/// circuit size's model code again in this crate, doubling the extension's build time).
fn boxed(model: BoxedModel, seed: u64) -> Box<dyn DynModel> {
    match model {
        BoxedModel::F32(model) => Box::new(Compiled { model, rng: seeded(seed), _scalar: core::marker::PhantomData }),
        BoxedModel::F64(model) => Box::new(Compiled { model, rng: seeded(seed), _scalar: core::marker::PhantomData }),
    }
}

/// A compiled model (native half; `decohere.Model` wraps it).
#[pyclass(module = "decohere._native")]
pub struct Model {
    worker: Worker<Box<dyn DynModel>>,
    inputs: usize,
    outputs: usize,
    param_len: usize,
    groups: Vec<(String, usize, usize)>,
}

impl Model {
    fn call<R: Send + 'static>(&self, f: impl FnOnce(&mut Box<dyn DynModel>) -> R + Send + 'static) -> PyResult<R> {
        self.worker.call(f).ok_or_else(|| internal("model"))
    }

    /// Checks a parameter vector and a `[batch, inputs]` array, naming the bad argument; returns the batch.
    fn check(&self, params: &[f64], inputs: &PyReadonlyArray2<'_, f64>) -> PyResult<(Vec<f64>, usize)> {
        if params.len() != self.param_len {
            return Err(bad(format!("params has {} values, the model has {}", params.len(), self.param_len)));
        }
        if let Some(x) = params.iter().find(|x| !x.is_finite()) {
            return Err(bad(format!("params contains {x}: parameters must be finite")));
        }
        let a = inputs.as_array();
        let (batch, d) = a.dim();
        if d != self.inputs {
            return Err(bad(format!("inputs has shape ({batch}, {d}), the model takes ({batch}, {})", self.inputs)));
        }
        if let Some(x) = a.iter().find(|x| !x.is_finite()) {
            return Err(bad(format!("inputs contains {x}: inputs must be finite")));
        }
        Ok((a.iter().copied().collect(), batch))
    }

    fn rows<'py>(py: Python<'py>, flat: Vec<f64>, batch: usize, width: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = Array2::from_shape_vec((batch, width), flat).map_err(|e| bad(format!("internal shape error: {e}")))?;
        Ok(a.into_pyarray(py))
    }
}

#[pymethods]
impl Model {
    /// Compiles `model` (JSON of a model section, e.g. `{"kind": "vqc", "layers": 5}`) for `inputs`
    /// observation values and `outputs` outputs, under `noise` (JSON) with `estimator` and `precision`;
    /// `critic` makes the last output a value head; `seed` drives stochastic estimators.
    #[new]
    #[pyo3(signature = (model, inputs, outputs, noise = "{}", estimator = "exact", precision = "f64", critic = false, seed = 0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &str,
        inputs: usize,
        outputs: usize,
        noise: &str,
        estimator: &str,
        precision: &str,
        critic: bool,
        seed: u64,
    ) -> PyResult<Self> {
        let spec: ModelSpec = serde_json::from_str(model)
            .map_err(|e| bad(format!("invalid model: {}", decohere::config::one_line(&e.to_string()))))?;
        let noise: NoiseSpec = serde_json::from_str(noise).map_err(|e| bad(format!("invalid noise: {e}")))?;
        noise.validate().py()?;
        let estimator = estimator.parse::<EstimatorSpec>().py()?;
        let precision = precision.parse::<Precision>().py()?;
        if inputs == 0 || outputs == 0 {
            return Err(bad(format!("inputs = {inputs}, outputs = {outputs}: a model needs at least one of each")));
        }
        spec.validate(inputs, outputs).py()?;
        let worker = Worker::spawn("model", move || {
            let ctx = BuildContext { inputs, outputs, critic, noise: &noise, estimator: estimator.0, precision };
            spec.build_boxed(&ctx).map(|m| boxed(m, seed))
        })
        .map_err(|e| match e {
            Ok(e) => crate::errors::value_error(e),
            Err(msg) => pyo3::exceptions::PyRuntimeError::new_err(msg),
        })?;
        let (inputs, outputs, param_len, groups) = worker.call(|m| m.shape()).ok_or_else(|| internal("model"))?;
        Ok(Model { worker, inputs, outputs, param_len, groups })
    }

    /// The model's published initialisation, drawn with `seed`.
    #[pyo3(signature = (seed = 0))]
    fn init_params<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(self.call(move |m| m.init(seed))?.py()?.into_pyarray(py))
    }

    /// Outputs for a batch: `inputs` `[batch, inputs]` → `[batch, outputs]`.
    fn forward<'py>(
        &self,
        py: Python<'py>,
        params: PyReadonlyArray1<'py, f64>,
        inputs: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = params.as_array().to_vec();
        let (x, batch) = self.check(&p, &inputs)?;
        let out = self.call(move |m| m.forward(&p, &x, batch))?.py()?;
        Self::rows(py, out, batch, self.outputs)
    }

    /// `⟨O_k⟩` for a batch, `[batch, observables]`, before any readout weights; `None` for a classical model.
    fn expectations<'py>(
        &self,
        py: Python<'py>,
        params: PyReadonlyArray1<'py, f64>,
        inputs: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        let p = params.as_array().to_vec();
        let (x, batch) = self.check(&p, &inputs)?;
        let Some(e) = self.call(move |m| m.expectations(&p, &x, batch))?.py()? else { return Ok(None) };
        let width = e.len().checked_div(batch).unwrap_or(0);
        Self::rows(py, e, batch, width).map(Some)
    }

    /// `Σ_i Σ_a dout[i, a] · ∂forward[i, a]/∂params`: the gradient of a loss whose gradient with respect to
    /// the outputs is `dout` (`[batch, outputs]`), exact through noise for the exact estimator.
    fn vjp<'py>(
        &self,
        py: Python<'py>,
        params: PyReadonlyArray1<'py, f64>,
        inputs: PyReadonlyArray2<'py, f64>,
        dout: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = params.as_array().to_vec();
        let (x, batch) = self.check(&p, &inputs)?;
        let g = dout.as_array();
        if g.dim() != (batch, self.outputs) {
            let (r, c) = g.dim();
            return Err(bad(format!("dout has shape ({r}, {c}), the outputs have shape ({batch}, {})", self.outputs)));
        }
        if let Some(v) = g.iter().find(|v| !v.is_finite()) {
            return Err(bad(format!("dout contains {v}: it must be finite")));
        }
        let g: Vec<f64> = g.iter().copied().collect();
        Ok(self.call(move |m| m.vjp(&p, &x, batch, &g))?.py()?.into_pyarray(py))
    }

    /// Changes the noise (JSON of a noise section).
    fn set_noise(&self, noise: &str) -> PyResult<()> {
        let n: NoiseSpec = serde_json::from_str(noise).map_err(|e| bad(format!("invalid noise: {e}")))?;
        n.validate().py()?;
        self.call(move |m| m.set_noise(&n))?.py()
    }

    /// Changes the estimator (`exact`, `trajectories:N`, `shots:N`).
    fn set_estimator(&self, estimator: &str) -> PyResult<()> {
        let e = estimator.parse::<EstimatorSpec>().py()?;
        self.call(move |m| m.set_estimator(e))?.py()
    }

    /// Observation length.
    #[getter]
    fn inputs(&self) -> usize {
        self.inputs
    }

    /// Number of outputs.
    #[getter]
    fn outputs(&self) -> usize {
        self.outputs
    }

    /// Number of parameters.
    #[getter]
    fn param_len(&self) -> usize {
        self.param_len
    }

    /// `(name, start, end)` of each parameter group, in the flat layout.
    #[getter]
    fn groups(&self) -> Vec<(String, usize, usize)> {
        self.groups.clone()
    }
}
