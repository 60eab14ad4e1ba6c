//! The VQC of seeds 003 and 002 and the TensorFlow Quantum tutorials: a re-uploading circuit (or seed 002's
//! hybrid circuit) read out as Q-values `(⟨O_a⟩ + 1)/2 · w_a`, softmax-PQC preferences `w_a·⟨O_a⟩` or raw
//! expectations, evaluated and differentiated under noise with any estimator.

use crate::error::{Error, Result};
#[cfg(feature = "fast")]
use crate::fast::exact::{ExactEngine, Kind, LANES};
#[cfg(feature = "fast")]
use crate::grad::TrajectoryTape;
use crate::grad::{DensityTape, StateTape};
use crate::model::readout::Readout;
use crate::model::{check_observation, forward_each, forward_vjp_each, BatchLossGrad, Model, ParamGroup, MAX_OUTPUTS};
use crate::sim::circuit::Circuit;
use crate::sim::estimator::Estimator;
use crate::sim::measure::shot_estimate;
use crate::sim::noise::NoiseModel;
use crate::sim::pauli::PauliString;
use crate::sim::pauli::MAX_OBSERVABLES;
use crate::sim::problem::Problem;
use crate::sim::reupload::Reupload;
use crate::sim::rng::{uniform, DefaultRng};
use crate::sim::vqc_shape::{VqcShape, MAX_CIRCUIT_BLOCKS};
use crate::Real;

/// A VQC on `n = log2(D)` qubits with gate capacity `CAP` and `K` density-matrix checkpoints.
///
/// Parameters, in this order: the circuit's blocks — λ (`L·n`, init 1) and θ (`(L+1)·n·3`, init U(0, π)) for
/// the re-uploading circuit; λ (`L·n`, init 1), φ (`L·n(n−1)/2`, init U(0, π)) and θ (`L·n·3`, init U(0, π))
/// for seed 002's [`Hqc`](crate::sim::hqc::Hqc) — then, unless the readout is [`Readout::Raw`], w (one per
/// observable; init 1 for [`Readout::Rescaled`], +1, −1, … for [`Readout::Weighted`]). Each block is a
/// parameter group of that name (`lambda`, `phi`, `theta`, `w`), at most four. Seed 002 does not say how it
/// initialised its circuit; φ and θ follow the TensorFlow Quantum tutorial's U(0, π) for rotation angles (φ
/// ∈ (0, π) is a CZ power in (0, 1)).
///
/// The same observable may be listed twice (the softmax-PQC's one `Z0Z1Z2Z3` shared by both actions with
/// weights (+1, −1)): each listed observable is one output, and the gradient sums over them.
///
/// The struct holds its simulation workspace (`(K + 3)·R²` complex numbers and about `4K` statevectors): keep
/// big ones in a `Box` or a static. `R` is the dimension of its density matrices: `D` (the default), or 2
/// for a **statevector-only** VQC on more qubits than a density matrix fits in memory (14 qubits: 4 GiB per
/// matrix in f64). That one evaluates noiseless circuits exactly and noisy ones by trajectories, and refuses
/// the estimators that need a density matrix ([`Error::NoDensityMatrix`]): exact under noise and shots.
///
/// Which engine evaluates it is decided when it is built and again whenever the noise, the estimator or
/// [`Vqc::set_reference_engines`] changes, never per call. With the `fast` feature the exact expectations (of
/// the exact and shot estimators) and exact gradients come from the compiled engines of [`crate::fast`] — the
/// Pauli basis under noise, a fused statevector without — with programs cached for the last two parameter
/// vectors (a DQN update alternates the target and online networks). They give the reference tapes' results
/// (within 1e-12 in f64, `core/tests/fast_equivalence.rs`) several times faster, for about `2·600·CAP` bytes of
/// programs and `(K + 2)·D²` reals more; a circuit whose program does not fit them runs on the reference tapes.
/// Trajectories under Pauli noise run on a [trajectory tape](crate::grad::trajectory_tape::TrajectoryTape)
/// (shared noiseless prefix and resolved gates; the same trajectories as one-by-one runs, summed in another
/// order). Noiselessly, [`Model::forward_batch`] and [`Model::forward_vjp_batch`] evaluate
/// [`crate::fast::exact::LANES`] samples side by side, with the same bits as one at a time. Shot gradients are
/// parameter shift with every shifted value estimated from shots; the exact values come from one reverse sweep
/// per observable ([`DensityTape::shift_gradient`]).
pub struct Vqc<T, const D: usize, const K: usize, const CAP: usize, const R: usize = D> {
    shape: VqcShape,
    readout: Readout,
    circuit: Circuit<T, CAP>,
    observables: [PauliString; MAX_OBSERVABLES],
    outputs: usize,
    noise: NoiseModel<T>,
    estimator: Estimator,
    /// The circuit's blocks, then `w` if the readout has weights: `groups[..group_count]`.
    groups: [ParamGroup; MAX_CIRCUIT_BLOCKS + 1],
    group_count: usize,
    /// Where w starts (= the circuit's parameter count) and ends (= the model's).
    w: (usize, usize),
    /// Exact expectations on the reference tapes even with the compiled engines built in.
    reference: bool,
    /// The engine, as [`Engine::choose`] decided from `noise`, `estimator` and `reference`.
    engine: Engine,
    ws: Workspace<T, D, K, CAP, R>,
}

/// Where exact expectations (and their reverse-mode gradients) come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ExactBy {
    /// The statevector tape: noiseless circuits.
    Statevector,
    /// The density-matrix tape.
    DensityMatrix,
    /// A compiled engine of [`crate::fast`]; the reference tape it is the twin of when its program does not fit.
    #[cfg(feature = "fast")]
    Compiled(Kind),
}

#[cfg(feature = "fast")]
impl ExactBy {
    /// The reference tape a compiled engine stands in for.
    fn reference(kind: Kind) -> Self {
        match kind {
            Kind::Statevector => ExactBy::Statevector,
            Kind::Pauli => ExactBy::DensityMatrix,
        }
    }
}

/// The engine that evaluates and differentiates a [`Vqc`]: one choice per noise model, estimator and reference
/// flag, so the evaluation paths below are matches on it alone.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Engine {
    /// Exact expectations and their reverse-mode gradients: the exact estimator, and trajectories without
    /// noise (each of which is the noiseless run).
    Exact(ExactBy),
    /// Each expectation estimated from `count` shots of the exact one; gradients by parameter shift on the
    /// density-matrix tape, every shifted value estimated from shots.
    Shots { exact: ExactBy, count: u32, readout: f64 },
    /// Pauli-noise trajectories sharing their noiseless prefix and resolved gates.
    #[cfg(feature = "fast")]
    SharedTrajectories { count: u32 },
    /// Trajectories one at a time on the statevector tape: quantum jumps (renormalised, so forward only) and the
    /// reference engines.
    Trajectories { count: u32 },
}

impl Engine {
    /// The engine for `estimator` under `noise`: compiled where the `fast` feature has one and `reference` is
    /// not asked for.
    fn choose<T: Real>(noise: &NoiseModel<T>, estimator: Estimator, reference: bool) -> Self {
        let noiseless = noise.is_noiseless();
        let tape = if noiseless { ExactBy::Statevector } else { ExactBy::DensityMatrix };
        #[cfg(feature = "fast")]
        let exact = if reference { tape } else { ExactBy::Compiled(Kind::for_noise(noise)) };
        // Without the compiled engines the reference tapes are all there is.
        #[cfg(not(feature = "fast"))]
        let (exact, _) = (tape, reference);
        match estimator {
            Estimator::Exact => Engine::Exact(exact),
            Estimator::Trajectories { .. } if noiseless => Engine::Exact(exact),
            Estimator::Shots { count, readout } => Engine::Shots { exact, count, readout },
            #[cfg(feature = "fast")]
            Estimator::Trajectories { count } if !reference && noise.is_pauli() => Engine::SharedTrajectories { count },
            Estimator::Trajectories { count } => Engine::Trajectories { count },
        }
    }

    /// The compiled engine it runs, if any.
    #[cfg(feature = "fast")]
    fn compiled(self) -> Option<Kind> {
        match self {
            Engine::Exact(ExactBy::Compiled(kind)) | Engine::Shots { exact: ExactBy::Compiled(kind), .. } => Some(kind),
            _ => None,
        }
    }
}

/// The simulation workspaces, apart from the model's description so that a [`Problem`] borrowing that runs on
/// them.
struct Workspace<T, const D: usize, const K: usize, const CAP: usize, const R: usize> {
    dm: DensityTape<T, R, K>,
    sv: StateTape<T, D>,
    #[cfg(feature = "fast")]
    traj: TrajectoryTape<T, D, K, CAP>,
    #[cfg(feature = "fast")]
    fast: ExactEngine<T, D, K, CAP, R>,
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const R: usize> Workspace<T, D, K, CAP, R> {
    /// `⟨O_k⟩` of one sample by `engine` (`out`: one per observable).
    fn expectations(
        &mut self,
        engine: Engine,
        p: &Problem<'_, T, CAP>,
        out: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        match engine {
            Engine::Exact(exact) => self.exact(exact, p, out),
            Engine::Shots { exact, count, readout } => {
                self.exact(exact, p, out)?;
                for (o, obs) in out.iter_mut().zip(p.observables) {
                    *o = shot_estimate(*o, (obs.x | obs.z).count_ones(), count, readout, rng)?;
                }
                Ok(())
            }
            #[cfg(feature = "fast")]
            Engine::SharedTrajectories { count } => self.traj.forward(p, count, rng, out),
            Engine::Trajectories { count } => {
                let k = out.len();
                let mut sum = [T::zero(); MAX_OUTPUTS];
                let mut one = [T::zero(); MAX_OUTPUTS];
                for _ in 0..count {
                    self.sv.forward_trajectory(p, rng, &mut one[..k])?;
                    for a in 0..k {
                        sum[a] = sum[a] + one[a];
                    }
                }
                for a in 0..k {
                    out[a] = sum[a] / T::of(count as f64);
                }
                Ok(())
            }
        }
    }

    fn exact(&mut self, exact: ExactBy, p: &Problem<'_, T, CAP>, out: &mut [T]) -> Result<()> {
        match exact {
            ExactBy::Statevector => self.sv.forward(p, out),
            ExactBy::DensityMatrix => self.dm.forward(p, out),
            #[cfg(feature = "fast")]
            ExactBy::Compiled(kind) => match self.fast.forward(p, out)? {
                true => Ok(()),
                false => self.exact(ExactBy::reference(kind), p, out),
            },
        }
    }

    /// Adds `∂/∂params Σ_k weights[k]·⟨O_k⟩` for the last [`Workspace::expectations`] (same engine and problem;
    /// `rng_start`: the generator as it was before it, for trajectories to replay; `rng`: for shots).
    fn vjp(
        &mut self,
        engine: Engine,
        p: &Problem<'_, T, CAP>,
        weights: &mut [T],
        rng_start: DefaultRng,
        rng: &mut DefaultRng,
        grad: &mut [T],
    ) -> Result<()> {
        match engine {
            Engine::Exact(exact) => self.exact_vjp(exact, p, weights, grad),
            Engine::Shots { count, readout, .. } => {
                // Parameter shift as hardware does it, each shifted expectation estimated from `count` shots; the
                // exact shifted values come from one reverse sweep per observable.
                let mut exact = [T::zero(); MAX_OUTPUTS];
                self.dm.forward(p, &mut exact[..weights.len()])?;
                self.dm.shift_gradient(p, weights, grad, |o, x| {
                    // A failed draw cannot happen: count ≥ 1 and readout were validated at construction.
                    shot_estimate(x, (o.x | o.z).count_ones(), count, readout, rng).unwrap_or(x)
                })
            }
            #[cfg(feature = "fast")]
            Engine::SharedTrajectories { count } => {
                let mut replay = rng_start;
                self.traj.backward(p, weights, count, &mut replay, grad)
            }
            Engine::Trajectories { count } => {
                let mut replay = rng_start;
                let scale = T::one() / T::of(count as f64);
                for w in weights.iter_mut() {
                    *w = *w * scale;
                }
                let mut one = [T::zero(); MAX_OUTPUTS];
                for _ in 0..count {
                    self.sv.forward_trajectory(p, &mut replay, &mut one[..weights.len()])?;
                    self.sv.backward(p, weights, grad)?;
                }
                Ok(())
            }
        }
    }

    fn exact_vjp(&mut self, exact: ExactBy, p: &Problem<'_, T, CAP>, weights: &[T], grad: &mut [T]) -> Result<()> {
        match exact {
            ExactBy::Statevector => self.sv.backward(p, weights, grad),
            ExactBy::DensityMatrix => self.dm.backward(p, weights, grad),
            // The compiled engines differentiate the exact forward pass they ran.
            #[cfg(feature = "fast")]
            ExactBy::Compiled(kind) => match self.fast.backward(p, weights, grad)? {
                true => Ok(()),
                false => self.exact_vjp(ExactBy::reference(kind), p, weights, grad),
            },
        }
    }
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const R: usize> Vqc<T, D, K, CAP, R> {
    /// The density matrices are the circuit's (`R = D`) or absent (`R = 2`, statevector only).
    const VALID: () = assert!(R == D || R == 2, "R must be D (with density matrices) or 2 (statevector only)");

    /// Whether this VQC has density matrices to evaluate noise exactly and take shots on.
    pub const HAS_DENSITY: bool = R == D;

    /// A VQC Q-function ([`Readout::Rescaled`]) on the re-uploading circuit `shape` (qubits must be `log2(D)`),
    /// one observable per action, noise and estimator.
    pub fn new(
        shape: Reupload,
        observables: &[PauliString],
        noise: NoiseModel<T>,
        estimator: Estimator,
    ) -> Result<Self> {
        Self::with_circuit(shape.into(), Readout::Rescaled, observables, noise, estimator)
    }

    /// A VQC on any circuit family with any readout: one output per observable.
    pub fn with_circuit(
        shape: VqcShape,
        readout: Readout,
        observables: &[PauliString],
        noise: NoiseModel<T>,
        estimator: Estimator,
    ) -> Result<Self> {
        let () = Self::VALID;
        let qubits = shape.qubits();
        if qubits != crate::sim::state::qubits_of(D) {
            return Err(Error::LengthMismatch { got: qubits, expected: crate::sim::state::qubits_of(D) });
        }
        if observables.is_empty() || observables.len() > MAX_OBSERVABLES.min(MAX_OUTPUTS) {
            return Err(Error::CapacityExceeded { capacity: MAX_OBSERVABLES.min(MAX_OUTPUTS) });
        }
        for o in observables {
            if o.min_qubits() > qubits {
                return Err(Error::QubitOutOfRange { qubit: o.min_qubits() - 1, qubits });
            }
        }
        noise.validate()?;
        match estimator {
            Estimator::Trajectories { count: 0 } | Estimator::Shots { count: 0, .. } => return Err(Error::ZeroCount),
            Estimator::Shots { readout, .. } => crate::error::check_probability("readout", readout, 1.0)?,
            _ => {}
        }
        Self::check_density(&noise, estimator)?;
        let circuit = shape.build::<T, CAP>()?;
        let mut obs = [PauliString::IDENTITY; MAX_OBSERVABLES];
        obs[..observables.len()].copy_from_slice(observables);
        let mut groups = [ParamGroup { name: "", start: 0, end: 0 }; MAX_CIRCUIT_BLOCKS + 1];
        let mut group_count = 0;
        let mut end = 0;
        for (name, len) in shape.blocks() {
            groups[group_count] = ParamGroup { name, start: end, end: end + len };
            group_count += 1;
            end += len;
        }
        let nw = if readout.has_weights() { observables.len() } else { 0 };
        if nw > 0 {
            groups[group_count] = ParamGroup { name: "w", start: end, end: end + nw };
            group_count += 1;
        }
        let reference = false;
        Ok(Vqc {
            shape,
            readout,
            circuit,
            observables: obs,
            outputs: observables.len(),
            noise,
            estimator,
            groups,
            group_count,
            w: (end, end + nw),
            reference,
            engine: Engine::choose(&noise, estimator, reference),
            ws: Workspace {
                dm: DensityTape::new(),
                sv: StateTape::new(),
                #[cfg(feature = "fast")]
                traj: TrajectoryTape::new(),
                #[cfg(feature = "fast")]
                fast: ExactEngine::new(Kind::for_noise(&noise)),
            },
        })
    }

    /// The circuit family and shape.
    pub fn shape(&self) -> &VqcShape {
        &self.shape
    }
    /// The readout.
    pub fn readout(&self) -> Readout {
        self.readout
    }
    /// The circuit.
    pub fn circuit(&self) -> &Circuit<T, CAP> {
        &self.circuit
    }
    /// The observables, one per action.
    pub fn observables(&self) -> &[PauliString] {
        &self.observables[..self.outputs]
    }
    /// The noise model.
    pub fn noise(&self) -> &NoiseModel<T> {
        &self.noise
    }
    /// The estimator.
    pub fn estimator(&self) -> Estimator {
        self.estimator
    }
    /// Changes the noise model (evaluation under other noise than training).
    pub fn set_noise(&mut self, noise: NoiseModel<T>) -> Result<()> {
        noise.validate()?;
        Self::check_density(&noise, self.estimator)?;
        self.noise = noise;
        self.choose();
        Ok(())
    }
    /// Runs the exact estimator on the reference tapes (`true`) or, with the `fast` feature, on the compiled
    /// engines (`false`, the default). Their results agree to rounding; this reproduces a build without the
    /// feature bit for bit — e.g. a microcontroller's training run, where last-bit differences grow through
    /// Adam. Without the feature the reference tapes are all there is.
    pub fn set_reference_engines(&mut self, reference: bool) {
        self.reference = reference;
        self.choose();
    }
    /// Whether the exact estimator runs on the reference tapes (see [`Vqc::set_reference_engines`]).
    pub fn reference_engines(&self) -> bool {
        self.reference || cfg!(not(feature = "fast"))
    }
    /// Changes the estimator.
    pub fn set_estimator(&mut self, estimator: Estimator) -> Result<()> {
        if matches!(estimator, Estimator::Trajectories { count: 0 } | Estimator::Shots { count: 0, .. }) {
            return Err(Error::ZeroCount);
        }
        Self::check_density(&self.noise, estimator)?;
        self.estimator = estimator;
        self.choose();
        Ok(())
    }

    /// Refuses, for a statevector-only VQC, what only a density matrix evaluates: an exact estimate under
    /// noise, and shots (their parameter-shift gradients sweep the density-matrix tape). Every other estimate
    /// runs on statevectors, whichever engine [`Engine::choose`] then picks, so none reaches the absent tapes.
    fn check_density(noise: &NoiseModel<T>, estimator: Estimator) -> Result<()> {
        let needs = match estimator {
            Estimator::Exact => !noise.is_noiseless(),
            Estimator::Shots { .. } => true,
            Estimator::Trajectories { .. } => false,
        };
        if needs && !Self::HAS_DENSITY {
            return Err(Error::NoDensityMatrix { qubits: crate::sim::state::qubits_of(D) });
        }
        Ok(())
    }

    /// Decides the engine again: the one place it is decided, after anything it depends on changed.
    fn choose(&mut self) {
        self.engine = Engine::choose(&self.noise, self.estimator, self.reference);
        #[cfg(feature = "fast")]
        if let Some(kind) = self.engine.compiled() {
            self.ws.fast.select(kind);
        }
    }

    /// The problem of one sample (`params`: the model's, of which the circuit reads its own) beside the
    /// workspace that evaluates it.
    fn split<'a>(
        &'a mut self,
        params: &'a [T],
        inputs: &'a [T],
    ) -> (Problem<'a, T, CAP>, &'a mut Workspace<T, D, K, CAP, R>) {
        let problem = Problem {
            circuit: &self.circuit,
            params: &params[..self.circuit.param_len()],
            inputs,
            noise: self.noise,
            observables: &self.observables[..self.outputs],
        };
        (problem, &mut self.ws)
    }

    /// The expectations `⟨O_a⟩` for one observation under the model's noise and estimator.
    pub fn expectations(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        self.check(params, obs, out)?;
        let (engine, k) = (self.engine, self.outputs);
        let (problem, ws) = self.split(params, obs);
        ws.expectations(engine, &problem, &mut out[..k], rng)
    }

    fn check(&self, params: &[T], obs: &[T], out: &[T]) -> Result<()> {
        if params.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.param_len() });
        }
        if out.len() < self.outputs {
            return Err(Error::LengthMismatch { got: out.len(), expected: self.outputs });
        }
        check_observation(obs, self.shape.qubits())
    }

    fn w(&self, params: &[T], a: usize) -> T {
        params[self.w.0 + a]
    }

    /// Output `a` from its expectation `e`: `Q_a = (⟨O_a⟩ + 1)/2 · w_a`, `z_a = w_a·⟨O_a⟩` or `⟨O_a⟩`.
    #[inline]
    fn q_value(&self, params: &[T], a: usize, e: T) -> T {
        match self.readout {
            Readout::Rescaled => (e + T::one()) * T::of(0.5) * self.w(params, a),
            Readout::Weighted => self.w(params, a) * e,
            Readout::Raw => e,
        }
    }

    /// The chain rule through the readout for one sample with expectations `e` and output gradient `dout`:
    /// adds `∂out_a/∂w_a` to the w group and writes the observables' weights `∂out_a/∂⟨O_a⟩` (Rescaled:
    /// `(⟨O_a⟩+1)/2` and `w_a/2`; Weighted: `⟨O_a⟩` and `w_a`; Raw: no w and 1).
    #[inline]
    fn chain(&self, params: &[T], e: &[T], dout: &[T], grad: &mut [T], weights: &mut [T]) {
        let ws = self.w.0;
        match self.readout {
            Readout::Rescaled => {
                for a in 0..self.outputs {
                    grad[ws + a] = grad[ws + a] + dout[a] * (e[a] + T::one()) * T::of(0.5);
                    weights[a] = dout[a] * self.w(params, a) * T::of(0.5);
                }
            }
            Readout::Weighted => {
                for a in 0..self.outputs {
                    grad[ws + a] = grad[ws + a] + dout[a] * e[a];
                    weights[a] = dout[a] * self.w(params, a);
                }
            }
            Readout::Raw => weights[..self.outputs].copy_from_slice(&dout[..self.outputs]),
        }
    }

    /// Whether batches run on a compiled exact engine (the noiseless statevector or the noisy Pauli basis),
    /// several samples at once: exactly when one sample would take its compiled path both ways and use no
    /// random numbers.
    #[cfg(feature = "fast")]
    fn batches(&self) -> bool {
        matches!(self.engine, Engine::Exact(ExactBy::Compiled(_)))
    }

    /// Checks a batch's lengths and observations (as `forward` checks each) before anything is evaluated.
    #[cfg(feature = "fast")]
    fn check_batch(&self, params: &[T], obs: &[T], count: usize, out: &[T]) -> Result<()> {
        let (d, k) = (self.shape.qubits(), self.outputs);
        if params.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.param_len() });
        }
        if obs.len() < count * d {
            return Err(Error::LengthMismatch { got: obs.len(), expected: count * d });
        }
        if out.len() < count * k {
            return Err(Error::LengthMismatch { got: out.len(), expected: count * k });
        }
        obs[..count * d].chunks_exact(d.max(1)).try_for_each(|o| check_observation(o, d))
    }

    /// The expectations of up to [`LANES`] samples side by side (`obs` packed; `keep`: for a gradient);
    /// `Ok(false)` when the compiled engine does not take them (then nothing was written).
    #[cfg(feature = "fast")]
    fn expectations_batch(&mut self, params: &[T], obs: &[T], count: usize, e: &mut [T], keep: bool) -> Result<bool> {
        let d = self.shape.qubits();
        let (problem, ws) = self.split(params, obs);
        ws.fast.forward_batch(&problem, d, count, e, keep)
    }
}

impl<T: Real, const D: usize, const K: usize, const CAP: usize, const R: usize> Model<T> for Vqc<T, D, K, CAP, R> {
    fn input_len(&self) -> usize {
        self.shape.qubits()
    }
    fn output_len(&self) -> usize {
        self.outputs
    }
    fn param_len(&self) -> usize {
        self.w.1
    }
    fn groups(&self) -> &[ParamGroup] {
        &self.groups[..self.group_count]
    }

    fn init(&self, params: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        if params.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: params.len(), expected: self.param_len() });
        }
        // Group by group in parameter order, so the re-uploading Q-function draws exactly as it always has.
        for g in self.groups() {
            for (i, p) in params[g.start..g.end].iter_mut().enumerate() {
                *p = match g.name {
                    "theta" | "phi" => uniform(rng, 0.0, core::f64::consts::PI),
                    "w" => T::of(self.readout.initial_weight(i)),
                    _ => T::one(),
                };
            }
        }
        Ok(())
    }

    fn forward(&mut self, params: &[T], obs: &[T], out: &mut [T], rng: &mut DefaultRng) -> Result<()> {
        self.expectations(params, obs, out, rng)?;
        for a in 0..self.outputs {
            out[a] = self.q_value(params, a, out[a]);
        }
        Ok(())
    }

    fn forward_vjp(
        &mut self,
        params: &[T],
        obs: &[T],
        out: &mut [T],
        loss_grad: &mut dyn FnMut(&[T], &mut [T]),
        grad: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        if grad.len() != self.param_len() {
            return Err(Error::LengthMismatch { got: grad.len(), expected: self.param_len() });
        }
        let k = self.outputs;
        let mut e = [T::zero(); MAX_OUTPUTS];
        // Trajectories are replayed for the backward pass: remember where their random stream started.
        let rng_start = rng.clone();
        self.expectations(params, obs, &mut e[..k], rng)?;
        for a in 0..k {
            out[a] = self.q_value(params, a, e[a]);
        }
        let mut dout = [T::zero(); MAX_OUTPUTS];
        loss_grad(&out[..k], &mut dout[..k]);
        let mut weights = [T::zero(); MAX_OUTPUTS];
        self.chain(params, &e[..k], &dout[..k], grad, &mut weights[..k]);
        let (engine, np) = (self.engine, self.circuit.param_len());
        let (problem, ws) = self.split(params, obs);
        ws.vjp(engine, &problem, &mut weights[..k], rng_start, rng, &mut grad[..np])
    }

    fn forward_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        #[cfg(feature = "fast")]
        if self.batches() {
            self.check_batch(params, obs, count, out)?;
            let (d, k) = (self.shape.qubits(), self.outputs);
            for c0 in (0..count).step_by(LANES) {
                let m = LANES.min(count - c0);
                let (o, q) = (&obs[c0 * d..(c0 + m) * d], &mut out[c0 * k..(c0 + m) * k]);
                let mut e = [T::zero(); LANES * MAX_OUTPUTS];
                if !self.expectations_batch(params, o, m, &mut e[..m * k], false)? {
                    forward_each(self, params, o, m, q, rng)?;
                    continue;
                }
                for (row, e) in q.chunks_exact_mut(k).zip(e.chunks_exact(k)) {
                    for a in 0..k {
                        row[a] = self.q_value(params, a, e[a]);
                    }
                }
            }
            return Ok(());
        }
        forward_each(self, params, obs, count, out, rng)
    }

    #[allow(clippy::too_many_arguments)]
    fn forward_vjp_batch(
        &mut self,
        params: &[T],
        obs: &[T],
        count: usize,
        out: &mut [T],
        loss_grad: &mut BatchLossGrad<'_, T>,
        grad: &mut [T],
        rng: &mut DefaultRng,
    ) -> Result<()> {
        #[cfg(feature = "fast")]
        if self.batches() {
            self.check_batch(params, obs, count, out)?;
            if grad.len() != self.param_len() {
                return Err(Error::LengthMismatch { got: grad.len(), expected: self.param_len() });
            }
            let (d, k) = (self.shape.qubits(), self.outputs);
            let np = self.circuit.param_len();
            for c0 in (0..count).step_by(LANES) {
                let m = LANES.min(count - c0);
                let (o, q) = (&obs[c0 * d..(c0 + m) * d], &mut out[c0 * k..(c0 + m) * k]);
                let mut e = [T::zero(); LANES * MAX_OUTPUTS];
                if !self.expectations_batch(params, o, m, &mut e[..m * k], true)? {
                    let mut shifted = |i: usize, o: &[T], g: &mut [T]| loss_grad(c0 + i, o, g);
                    forward_vjp_each(self, params, o, m, q, &mut shifted, grad, rng)?;
                    continue;
                }
                // Per sample in order, as forward_vjp: outputs, the loss's gradient, the w group, the weights.
                let mut weights = [T::zero(); LANES * MAX_OUTPUTS];
                for (s, (row, e)) in q.chunks_exact_mut(k).zip(e.chunks_exact(k)).enumerate() {
                    for a in 0..k {
                        row[a] = self.q_value(params, a, e[a]);
                    }
                    let mut dout = [T::zero(); MAX_OUTPUTS];
                    loss_grad(c0 + s, row, &mut dout[..k]);
                    self.chain(params, e, &dout[..k], grad, &mut weights[s * k..(s + 1) * k]);
                }
                let (problem, ws) = self.split(params, o);
                if !ws.fast.backward_batch(&problem, d, &weights[..m * k], &mut grad[..np])? {
                    return Err(Error::NoForwardPass);
                }
            }
            return Ok(());
        }
        forward_vjp_each(self, params, obs, count, out, loss_grad, grad, rng)
    }
}
