//! `decohere bench`: the project's own speed figures for the workloads peers are timed on — the 4-qubit,
//! 5-layer re-uploading circuit with per-moment depolarize(0.003): forward, forward + gradient, a full DQN
//! update of batch 16, exact density matrix and noiseless statevector, f64 and f32 — as the median of many
//! repetitions, plus the cost curve over 2–10 qubits (reference density matrix, compiled Pauli-basis and
//! statevector engines). `forward_*` and `dqn_update_*` are what training runs
//! (the `Vqc` on its compiled engines); `reference_*` time the reference tapes on the same circuit.
//! `forward_<engine>` repeats one parameter vector, so the compiled program is reused;
//! `forward_fresh_params_<engine>` changes the parameters on every call and includes the compile. The
//! `traj100` rows use TensorFlow Quantum's estimator (100 trajectories per expectation; gradients by the
//! trajectory tape's adjoint), and `forward_gradient_traj100_paramshift` its gradient too (parameter shift,
//! 100 trajectories per shifted run): the like-for-like figures for TFQ's noisy rows.

use crate::error::Result;
use clap::Args;
use decohere_core::fast::pauli::{PauliProgram, PauliTape};
use decohere_core::fast::statevector::{FastStateTape, StateProgram};
use decohere_core::grad::{parameter_shift_trajectories, DensityTape, StateTape};
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::Problem;
use decohere_core::{
    Dqn, DqnConfig, Encoding, Estimator, Model, NoiseModel, PauliString, Real, Reupload, Transition, Vqc,
};
use serde::Serialize;
use std::hint::black_box;
use std::time::Instant;

/// `decohere bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// One JSON object per line instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Fewer repetitions (a quick look; noisier figures).
    #[arg(long)]
    pub quick: bool,
    /// Also time whole training of the `tfq-tutorial` preset (minutes).
    #[arg(long)]
    pub training: bool,
}

/// One measured figure.
#[derive(Serialize, Debug, Clone)]
pub struct Metric {
    /// What was measured.
    pub metric: String,
    /// Unit of `value`.
    pub unit: &'static str,
    /// Median over repetitions.
    pub value: f64,
    /// Repetitions measured.
    pub reps: usize,
}

/// Median time of `f` in microseconds over `reps` batches of `inner` calls each. The first error of a call
/// fails the bench with it: a failing call must not be timed as if it had worked.
fn time_us(reps: usize, inner: usize, mut f: impl FnMut() -> decohere_core::Result<()>) -> Result<f64> {
    for _ in 0..inner.div_ceil(4).max(1) {
        f()?;
    }
    let mut v = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t = Instant::now();
        for _ in 0..inner {
            f()?;
        }
        v.push(t.elapsed().as_secs_f64() * 1e6 / inner as f64);
    }
    v.sort_by(f64::total_cmp);
    Ok(v[v.len() / 2])
}

const P: f64 = 0.003;

/// Trajectories per expectation of the sampled rows: TensorFlow Quantum's `NoisyControlledPQC` setting in
/// `tests/peers/bench_peers.py`.
const TRAJECTORIES: u32 = 100;

fn circuit_workloads<T: Real>(name: &str, reps: usize, out: &mut Vec<Metric>) -> Result<()> {
    let shape = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
    let c = shape.build::<T, 128>()?;
    let mut rng = seeded(1);
    let params: Vec<T> = (0..c.param_len()).map(|_| uniform(&mut rng, 0.0, 3.0)).collect();
    let x: Vec<T> = (0..4).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
    let obs = [PauliString::parse("Z0Z1")?, PauliString::parse("Z2Z3")?];
    let noise = NoiseModel::per_moment_depolarize(T::of(P))?;
    let mut e = [T::zero(); 2];
    let w = [T::one(), T::of(-0.5)];
    let mut grad = vec![T::zero(); c.param_len()];
    let mut dm = Box::new(DensityTape::<T, 16, 48>::new());
    let mut sv = StateTape::<T, 16>::new();
    let push = |out: &mut Vec<Metric>, m: String, v: f64| out.push(Metric { metric: m, unit: "us", value: v, reps });
    let v = time_us(reps, 50, || dm.forward(&Problem::new(&c, &params, &x, &noise, &obs), &mut e))?;
    push(out, format!("reference_forward_density_p0.003_{name}"), v);
    let v = time_us(reps, 20, || {
        dm.forward(&Problem::new(&c, &params, &x, &noise, &obs), &mut e)?;
        dm.backward(&Problem::new(&c, &params, &x, &noise, &obs), &w, &mut grad)
    })?;
    push(out, format!("reference_forward_gradient_density_p0.003_{name}"), v);
    let v = time_us(reps, 500, || sv.forward(&Problem::noiseless(&c, &params, &x, &obs), &mut e))?;
    push(out, format!("reference_forward_statevector_noiseless_{name}"), v);
    let v = time_us(reps, 200, || {
        sv.forward(&Problem::noiseless(&c, &params, &x, &obs), &mut e)?;
        sv.backward(&Problem::noiseless(&c, &params, &x, &obs), &w, &mut grad)
    })?;
    push(out, format!("reference_forward_gradient_statevector_noiseless_{name}"), v);
    // TensorFlow Quantum's noisy gradient, the same way: parameter shift, 100 trajectories per shifted run.
    let mut psi = Box::new(decohere_core::StateVector::<T, 16>::new());
    let v = time_us(reps.min(5), 1, || {
        let (noise, r) = (&noise, &mut rng);
        parameter_shift_trajectories(&c, &params, &x, noise, &obs, &w, TRAJECTORIES, &mut psi, r, &mut grad)
    })?;
    push(out, format!("forward_gradient_traj100_paramshift_p0.003_{name}"), v);
    black_box(&grad);
    Ok(())
}

/// The model-level figures: `Vqc` forward and forward + gradient of one sample, and a forward batch of 16, on
/// the engines training uses (compiled Pauli-basis and statevector programs).
fn model_workloads<T: Real>(name: &str, reps: usize, out: &mut Vec<Metric>) -> Result<()> {
    let shape = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
    let obs = [PauliString::parse("Z0Z1")?, PauliString::parse("Z2Z3")?];
    // (noisy, estimator, name, inner-loop scale): the exact density matrix, TFQ's estimator (100 trajectories,
    // each an exact statevector run), and the noiseless statevector.
    let traj = Estimator::Trajectories { count: TRAJECTORIES };
    for (noisy, estimator, kind, scale) in [
        (true, Estimator::Exact, "density_p0.003", 10),
        (true, traj, "traj100_p0.003", 1),
        (false, Estimator::Exact, "statevector_noiseless", 100),
    ] {
        let noise = if noisy { NoiseModel::per_moment_depolarize(T::of(P))? } else { NoiseModel::Noiseless };
        let mut q = Box::new(Vqc::<T, 16, 48, 128>::new(shape, &obs, noise, estimator)?);
        let mut rng = seeded(1);
        let mut params = vec![T::zero(); q.param_len()];
        q.init(&mut params, &mut rng)?;
        let x: Vec<T> = (0..4).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let mut qv = [T::zero(); 2];
        let mut grad = vec![T::zero(); q.param_len()];
        let v = time_us(reps, 20 * scale, || q.forward(&params, &x, &mut qv, &mut rng))?;
        out.push(Metric { metric: format!("forward_{kind}_{name}"), unit: "us", value: v, reps });
        // The same forward with other parameters on every call: the model caches compiled programs for its
        // last two parameter vectors, so cycling through three compiles one each time (what a forward right
        // after an optimiser step costs, and what a peer that resolves its parameters per call pays).
        let fresh: Vec<Vec<T>> = (0..3).map(|k| params.iter().map(|&p| p + T::of(0.01 * k as f64)).collect()).collect();
        let mut k = 0;
        let v = time_us(reps, 20 * scale, || {
            k = (k + 1) % fresh.len();
            q.forward(&fresh[k], &x, &mut qv, &mut rng)
        })?;
        out.push(Metric { metric: format!("forward_fresh_params_{kind}_{name}"), unit: "us", value: v, reps });
        let v = time_us(reps, 10 * scale, || {
            q.forward_vjp(&params, &x, &mut qv, &mut |_, d: &mut [T]| d.fill(T::one()), &mut grad, &mut rng)
        })?;
        out.push(Metric { metric: format!("forward_gradient_{kind}_{name}"), unit: "us", value: v, reps });
        let v = time_us(reps, 10 * scale, || {
            k = (k + 1) % fresh.len();
            q.forward_vjp(&fresh[k], &x, &mut qv, &mut |_, d: &mut [T]| d.fill(T::one()), &mut grad, &mut rng)
        })?;
        out.push(Metric { metric: format!("forward_gradient_fresh_params_{kind}_{name}"), unit: "us", value: v, reps });
        // A batch of 16 through `forward_batch`, as a DQN update's targets go (the noiseless engine runs
        // samples side by side; the noisy one takes them in turn).
        let xs: Vec<T> = (0..16 * 4).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
        let mut qs = [T::zero(); 32];
        let v = time_us(reps, 2 * scale, || q.forward_batch(&params, &xs, 16, &mut qs, &mut rng))?;
        out.push(Metric { metric: format!("forward_batch16_{kind}_{name}"), unit: "us", value: v, reps });
    }
    Ok(())
}

/// A DQN update of batch 16: exact under noise (`density`), from 100 trajectories with the trajectory tape's
/// adjoint gradient (`traj100`), or noiseless.
fn update_workload<T: Real>(name: &str, kind: &str, reps: usize, out: &mut Vec<Metric>) -> Result<()> {
    let shape = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
    let obs = [PauliString::parse("Z0Z1")?, PauliString::parse("Z2Z3")?];
    let (noisy, estimator, inner) = match kind {
        "density_p0.003" => (true, Estimator::Exact, 3),
        "traj100_p0.003" => (true, Estimator::Trajectories { count: TRAJECTORIES }, 1),
        _ => (false, Estimator::Exact, 20),
    };
    let noise = if noisy { NoiseModel::per_moment_depolarize(T::of(P))? } else { NoiseModel::Noiseless };
    let q = Vqc::<T, 16, 48, 128>::new(shape, &obs, noise, estimator)?;
    let mut cfg = DqnConfig::TFQ;
    cfg.memory = 1000;
    let mut agent = Box::new(Dqn::<T, _, 128, 4, 1000>::new(q, cfg, 3)?);
    let mut rng = seeded(2);
    for i in 0..200 {
        let s: [T; 4] = std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
        let n: [T; 4] = std::array::from_fn(|_| uniform(&mut rng, -1.0, 1.0));
        let t = Transition::<T, 4> {
            obs: s,
            action: (i % 2) as u16,
            reward: T::one(),
            next_obs: n,
            terminated: i % 7 == 0,
        };
        agent.observe(&t.obs, t.action as usize, t.reward, &t.next_obs, t.terminated)?;
    }
    let v = time_us(reps, inner, || agent.update().map(|_| ()))?;
    out.push(Metric { metric: format!("dqn_update_batch16_{kind}_{name}"), unit: "us", value: v, reps });
    black_box(agent.q_function().param_len());
    Ok(())
}

fn cost_curve<const D: usize>(reps: usize, out: &mut Vec<Metric>) -> Result<()> {
    let n = D.trailing_zeros() as usize;
    let shape = Reupload { qubits: n, layers: 5, encoding: Encoding::Tanh };
    let c = shape.build::<f64, 512>()?;
    let mut rng = seeded(1);
    let params: Vec<f64> = (0..c.param_len()).map(|_| uniform(&mut rng, 0.0, 3.0)).collect();
    let x: Vec<f64> = (0..n).map(|_| uniform(&mut rng, -1.0, 1.0)).collect();
    let noise = NoiseModel::per_moment_depolarize(P)?;
    let mut rho = Box::new(decohere_core::DensityMatrix::<f64, D>::new());
    let inner = (1usize << 16 >> (2 * n)).max(1);
    let v = time_us(reps.min(if n >= 9 { 3 } else { reps }), inner, || {
        use decohere_core::QuantumState;
        rho.reset();
        c.run_density(&mut rho, &params, &x, &noise)
    })?;
    out.push(Metric { metric: format!("cost_curve_forward_density_{n}q_f64"), unit: "us", value: v, reps });
    // The compiled engines training runs on: the Pauli basis under the same noise, the statevector without.
    let obs = [PauliString::z(0), PauliString::z(n - 1)];
    let mut e = [0.0; 2];
    let mut prog = Box::new(PauliProgram::<f64, 512>::compile(&c, &params, &noise)?);
    let mut tape = Box::new(PauliTape::<f64, D, 1>::new());
    let v = time_us(reps.min(if n >= 9 { 3 } else { reps }), inner, || {
        prog.bind(&c, &params, &x).and_then(|()| tape.forward(&prog, &obs, &mut e))
    })?;
    out.push(Metric { metric: format!("cost_curve_forward_pauli_{n}q_f64"), unit: "us", value: v, reps });
    let mut sp = Box::new(StateProgram::<f64, 512>::compile(&c, &params)?);
    let mut sv = Box::new(FastStateTape::<f64, D, 1>::new());
    let v = time_us(reps, (1usize << 14 >> n).max(1), || {
        sp.bind(&c, &params, &x).and_then(|()| sv.forward(&sp, &obs, &mut e))
    })?;
    out.push(Metric { metric: format!("cost_curve_forward_statevector_{n}q_f64"), unit: "us", value: v, reps });
    Ok(())
}

/// Runs the benchmarks.
pub fn bench_cmd(a: BenchArgs) -> Result<()> {
    let reps = if a.quick { 5 } else { 21 };
    let mut out = Vec::new();
    model_workloads::<f64>("f64", reps, &mut out)?;
    model_workloads::<f32>("f32", reps, &mut out)?;
    circuit_workloads::<f64>("f64", reps, &mut out)?;
    circuit_workloads::<f32>("f32", reps, &mut out)?;
    for kind in ["density_p0.003", "traj100_p0.003", "statevector_noiseless"] {
        update_workload::<f64>("f64", kind, reps, &mut out)?;
        update_workload::<f32>("f32", kind, reps, &mut out)?;
    }
    cost_curve::<4>(reps, &mut out)?;
    cost_curve::<8>(reps, &mut out)?;
    cost_curve::<16>(reps, &mut out)?;
    cost_curve::<32>(reps, &mut out)?;
    cost_curve::<64>(reps, &mut out)?;
    cost_curve::<128>(reps, &mut out)?;
    cost_curve::<256>(reps, &mut out)?;
    cost_curve::<512>(reps, &mut out)?;
    cost_curve::<1024>(reps, &mut out)?;
    if a.training {
        let mut cfg = crate::presets::train_preset("tfq-tutorial")?;
        cfg.eval_episodes = 10;
        let mut agent = crate::agent::build(&cfg.agent_spec())?;
        let t = Instant::now();
        let o = crate::train::train(&mut *agent, &cfg, &mut |_, _| Ok(()))?;
        out.push(Metric {
            metric: "tfq_tutorial_training_wall".into(),
            unit: "s",
            value: t.elapsed().as_secs_f64(),
            reps: 1,
        });
        out.push(Metric {
            metric: "tfq_tutorial_training_episodes".into(),
            unit: "episodes",
            value: o.curve.len() as f64,
            reps: 1,
        });
    }
    // Every row records the kernels' vector path it ran on (`--isa`): the same bits on every path, not the
    // same time.
    #[derive(Serialize)]
    struct Row<'a> {
        #[serde(flatten)]
        m: &'a Metric,
        isa: &'static str,
    }
    let isa = decohere_core::fast::isa::selected().name();
    if !a.json {
        println!("kernels: {isa} (this CPU runs up to {})", decohere_core::fast::isa::detect().name());
    }
    for m in &out {
        if a.json {
            println!("{}", serde_json::to_string(&Row { m, isa }).unwrap_or_default());
        } else {
            println!("{:55} {:>12.2} {}", m.metric, m.value, m.unit);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A failing call fails the measurement with its error instead of being timed, whether it fails in the
    /// warm-up or later.
    #[test]
    fn a_failing_call_is_an_error_not_a_time() {
        let e = time_us(3, 4, || Err(decohere_core::Error::ZeroCount)).unwrap_err();
        assert_eq!(e.0, decohere_core::Error::ZeroCount.to_string());
        let mut calls = 0;
        let late = time_us(3, 4, || {
            calls += 1;
            if calls > 5 {
                Err(decohere_core::Error::NoForwardPass)
            } else {
                Ok(())
            }
        });
        assert!(late.is_err());
        assert!(time_us(3, 4, || Ok(())).unwrap() >= 0.0);
    }
}
