//! The core's hot paths make no heap allocation: a counting global allocator watches each measured region.
//!
//! Counting is per thread (the test harness allocates on its own threads, and tests run in parallel), and
//! only between [`count_allocations`]'s start and end, so the setup outside a region — boxing the big
//! workspaces, building expected values — is free to allocate.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use decohere_core::grad::{parameter_shift_density, DensityTape, StateTape};
use decohere_core::model::dense_head::DenseHead;
use decohere_core::model::vqc::Vqc;
use decohere_core::model::Model;
use decohere_core::sim::measure::{apply_readout_error, sample_index, shot_estimate};
use decohere_core::sim::reupload::Reupload;
use decohere_core::sim::rng::{seeded, uniform};
use decohere_core::Problem;
use decohere_core::{
    A2c, A2cConfig, Activation, Angle, C51Config, Channel, Circuit, DensityMatrix, Dqn, DqnConfig, Encoding, Estimator,
    GateKind, GaussianHead, Horizon, Mlp, MlpShape, NoiseModel, OffPolicyAgent, PauliString, Ppo, PpoConfig,
    PrioritizedConfig, PrioritizedReplay, QuantumState, Reinforce, ReinforceConfig, ReplaySampler, StateVector, C51,
};

// ---------------------------------------------------------------------------------------------------------
// The counting allocator
// ---------------------------------------------------------------------------------------------------------

thread_local! {
    // `const` initialisers without destructors: reading them never allocates or registers anything.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct CountingAllocator;

impl CountingAllocator {
    #[inline]
    fn note(&self) {
        // `try_with`: the allocator also runs while thread-locals are being torn down.
        if COUNTING.try_with(Cell::get).unwrap_or(false) {
            let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
        }
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator; the bookkeeping touches only
// thread-local `Cell`s, which neither allocate nor re-enter the allocator.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        self.note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        self.note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        self.note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // A free inside a region means something was allocated somewhere: count it too.
        self.note();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Runs `f` and returns its result with the number of allocator calls (allocations, reallocations and
/// frees) it made on this thread.
fn count_allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    ALLOCATIONS.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, ALLOCATIONS.with(Cell::get))
}

/// Runs `f`, failing the test if it touched the heap. Use this for every new hot path.
#[track_caller]
fn assert_no_alloc<R>(what: &str, f: impl FnOnce() -> R) -> R {
    let (r, n) = count_allocations(f);
    assert_eq!(n, 0, "{what}: {n} heap allocator call(s)");
    r
}

/// Runs `f` on a thread with a 64 MiB stack: these tests build models on the stack on purpose (where a
/// microcontroller would), and a debug build keeps several copies of a ~0.5 MiB model alive at once, more than
/// the test harness's 2 MiB threads hold. Allocation counts are per thread, so `f` counts its own.
fn on_big_stack(f: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(f)
        .expect("spawning the test thread")
        .join()
        .unwrap_or_else(|p| std::panic::resume_unwind(p));
}

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = count_allocations(|| vec![1u8; 10]);
    assert_eq!(n, 1);
    let ((), n) = count_allocations(|| drop(v));
    assert_eq!(n, 1);
    let (_, n) = count_allocations(|| Box::new([0u64; 4]));
    assert!(n >= 1);
    let (_, n) = count_allocations(|| [0u64; 4]);
    assert_eq!(n, 0);
}

// ---------------------------------------------------------------------------------------------------------
// The seed-003 setting: 4 qubits, 5 layers, per-moment depolarize(0.003)
// ---------------------------------------------------------------------------------------------------------

const SHAPE: Reupload = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };
const CAP: usize = 128;
const D: usize = 16;
type Vqc4 = Vqc<f64, D, 48, CAP>;

fn params_and_inputs() -> (Vec<f64>, [f64; 4]) {
    let mut rng = seeded(3);
    let params = (0..SHAPE.param_len()).map(|_| uniform(&mut rng, -3.0, 3.0)).collect();
    let inputs = [0.3, -1.2, 0.7, 2.0];
    (params, inputs)
}

fn observables() -> [PauliString; 2] {
    [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap()]
}

#[test]
fn building_circuits_does_not_allocate() {
    let c = assert_no_alloc("Reupload::build", || SHAPE.build::<f64, CAP>().unwrap());
    assert_eq!(c.moments(), 43);
    assert_no_alloc("Circuit::new / append / append_unitary / new_moment", || {
        let mut c = Circuit::<f64, 32>::new(3).unwrap();
        c.append(GateKind::H, &[0], Angle::Fixed(0.0)).unwrap();
        c.append(GateKind::Cnot, &[0, 2], Angle::Fixed(0.0)).unwrap();
        c.new_moment();
        c.append(GateKind::CPhase, &[1, 2], Angle::Param(0)).unwrap();
        c.append(GateKind::Rx, &[1], Angle::Encoded { input: 0, scale: 1, encoding: Encoding::Arctan }).unwrap();
        let z = decohere_core::sim::complex::zero::<f64>();
        let one = decohere_core::sim::complex::one::<f64>();
        c.append_unitary(2, [[z, one], [one, z]]).unwrap();
        // Errors are values too: building one must not allocate either.
        assert!(c.append(GateKind::Rx, &[7], Angle::Fixed(0.0)).is_err());
        c
    });
    assert_no_alloc("PauliString::parse, NoiseModel and Channel constructors", || {
        let p = PauliString::parse("X0 Y2 Z3").unwrap();
        let n = NoiseModel::per_moment_depolarize(0.003).unwrap();
        let g = NoiseModel::per_gate(Channel::amplitude_damp(0.01).unwrap(), Some(Channel::depolarize2(0.02).unwrap()))
            .unwrap();
        assert!(Channel::<f64>::depolarize(0.8).is_err());
        (p, n, g)
    });
}

#[test]
fn running_and_measuring_do_not_allocate() {
    let c = SHAPE.build::<f64, CAP>().unwrap();
    let (params, inputs) = params_and_inputs();
    let noise = NoiseModel::per_moment_depolarize(0.003).unwrap();
    let per_gate =
        NoiseModel::per_gate(Channel::amplitude_damp(0.01).unwrap(), Some(Channel::depolarize2(0.02).unwrap()))
            .unwrap();
    let obs = observables();
    let mut psi = Box::new(StateVector::<f64, D>::new());
    let mut rho = Box::new(DensityMatrix::<f64, D>::new());
    let mut rng = seeded(9);
    let mut record = [0u32; 64];
    let mut probs = [0.0f64; D];

    assert_no_alloc("Circuit::run on a statevector", || {
        psi.reset();
        c.run(&mut *psi, &params, &inputs).unwrap();
    });
    assert_no_alloc("Circuit::run_density, per-moment depolarize(0.003)", || {
        rho.reset();
        c.run_density(&mut rho, &params, &inputs, &noise).unwrap();
    });
    assert_no_alloc("Circuit::run_density, per-gate amplitude_damp + depolarize2", || {
        rho.reset();
        c.run_density(&mut rho, &params, &inputs, &per_gate).unwrap();
    });
    assert_no_alloc("expectations and probabilities", || {
        let mut acc = 0.0;
        for o in &obs {
            acc += rho.expectation(o).unwrap() + psi.expectation(o).unwrap();
        }
        rho.probabilities(&mut probs).unwrap();
        psi.probabilities(&mut probs).unwrap();
        acc += rho.probability_one_raw(2) + rho.purity() + rho.trace().re + rho.hermiticity_defect();
        acc
    });
    assert_no_alloc("trajectories, recorded and not", || {
        for _ in 0..20 {
            c.run_trajectory(&mut psi, &params, &inputs, &noise, &mut rng, Some(&mut record)).unwrap();
            c.run_trajectory(&mut psi, &params, &inputs, &per_gate, &mut rng, None).unwrap();
        }
    });
    assert_no_alloc("shot sampling", || {
        let mut acc = 0.0;
        for o in &obs {
            acc += shot_estimate(rho.expectation(o).unwrap(), 2, 1000, 0.01, &mut rng).unwrap();
        }
        let i = sample_index(&probs, &mut rng).unwrap();
        let j = apply_readout_error(i, 4, 0.02, &mut rng);
        (acc, j)
    });

    // f32 too (the microcontroller scalar).
    let c32 = SHAPE.build::<f32, CAP>().unwrap();
    let p32: Vec<f32> = params.iter().map(|&x| x as f32).collect();
    let i32s = inputs.map(|x| x as f32);
    let noise32 = NoiseModel::per_moment_depolarize(0.003f32).unwrap();
    let mut rho32 = Box::new(DensityMatrix::<f32, D>::new());
    assert_no_alloc("Circuit::run_density in f32", || {
        rho32.reset();
        c32.run_density(&mut rho32, &p32, &i32s, &noise32).unwrap();
        rho32.expectation(&obs[0]).unwrap()
    });
}

#[test]
fn gradients_do_not_allocate() {
    let c = SHAPE.build::<f64, CAP>().unwrap();
    let (params, inputs) = params_and_inputs();
    let noise = NoiseModel::per_moment_depolarize(0.003).unwrap();
    let pauli_noise = NoiseModel::PerMoment(Channel::pauli(0.01, 0.0, 0.02).unwrap());
    let obs = observables();
    let weights = [0.7, -0.4];
    let mut out = [0.0; 2];
    let mut grad = vec![0.0; c.param_len()];
    let mut rng = seeded(4);

    // Every moment checkpointed, and too few checkpoints (the recomputing path).
    let mut full = Box::new(DensityTape::<f64, D, 48>::new());
    let mut sparse = Box::new(DensityTape::<f64, D, 5>::new());
    assert_no_alloc("DensityTape<_, 16, 48> forward + backward", || {
        full.forward(&Problem::new(&c, &params, &inputs, &noise, &obs), &mut out).unwrap();
        full.backward(&Problem::new(&c, &params, &inputs, &noise, &obs), &weights, &mut grad).unwrap();
    });
    assert_no_alloc("DensityTape<_, 16, 5> forward + backward", || {
        sparse.forward(&Problem::new(&c, &params, &inputs, &noise, &obs), &mut out).unwrap();
        sparse.backward(&Problem::new(&c, &params, &inputs, &noise, &obs), &weights, &mut grad).unwrap();
    });
    let mut tape = Box::new(StateTape::<f64, D>::new());
    assert_no_alloc("StateTape forward + backward", || {
        tape.forward(&Problem::noiseless(&c, &params, &inputs, &obs), &mut out).unwrap();
        tape.backward(&Problem::noiseless(&c, &params, &inputs, &obs), &weights, &mut grad).unwrap();
    });
    assert_no_alloc("StateTape trajectory forward + backward", || {
        for _ in 0..10 {
            tape.forward_trajectory(&Problem::new(&c, &params, &inputs, &pauli_noise, &obs), &mut rng, &mut out)
                .unwrap();
            tape.backward(&Problem::noiseless(&c, &params, &inputs, &obs), &weights, &mut grad).unwrap();
        }
    });
    let mut rho = Box::new(DensityMatrix::<f64, D>::new());
    assert_no_alloc("parameter_shift_density", || {
        parameter_shift_density(&c, &params, &inputs, &noise, &mut rho, &mut grad, |r| {
            r.expectation_raw(&obs[0]) * weights[0] + r.expectation_raw(&obs[1]) * weights[1]
        })
        .unwrap();
    });
    assert!(grad.iter().all(|g| g.is_finite()));
}

#[test]
fn vqc_forward_and_vjp_do_not_allocate_with_any_estimator() {
    on_big_stack(vqc_forward_and_vjp);
}

fn vqc_forward_and_vjp() {
    let (_, inputs) = params_and_inputs();
    let noises = [
        NoiseModel::Noiseless,
        NoiseModel::per_moment_depolarize(0.003).unwrap(),
        NoiseModel::PerMoment(Channel::amplitude_damp(0.01).unwrap()),
    ];
    let estimators =
        [Estimator::Exact, Estimator::Trajectories { count: 8 }, Estimator::Shots { count: 64, readout: 0.01 }];
    let mut rng = seeded(5);
    for noise in noises {
        for estimator in estimators {
            let what = format!("{noise:?}, {estimator:?}");
            // Built on the stack inside the region (~210 KiB), boxed outside it.
            let built = assert_no_alloc(&format!("Vqc::new ({what})"), || {
                Vqc4::new(SHAPE, &observables(), noise, estimator).unwrap()
            });
            let mut q = Box::new(built);
            let mut params = vec![0.0; q.param_len()];
            q.init(&mut params, &mut rng).unwrap();
            let mut grad = vec![0.0; q.param_len()];
            let mut out = [0.0; 2];
            let mut loss = |o: &[f64], d: &mut [f64]| {
                for (d, o) in d.iter_mut().zip(o) {
                    *d = 2.0 * (o - 0.5);
                }
            };
            assert_no_alloc(&format!("Vqc::forward ({what})"), || {
                q.forward(&params, &inputs, &mut out, &mut rng).unwrap();
            });
            assert_no_alloc(&format!("Vqc::expectations ({what})"), || {
                q.expectations(&params, &inputs, &mut out, &mut rng).unwrap();
            });
            let r = assert_no_alloc(&format!("Vqc::forward_vjp ({what})"), || {
                q.forward_vjp(&params, &inputs, &mut out, &mut loss, &mut grad, &mut rng)
            });
            // Trajectory gradients of quantum jumps are refused (an error value, still no allocation).
            let jumps = !noise.is_pauli() && matches!(estimator, Estimator::Trajectories { .. });
            assert_eq!(r.is_err(), jumps, "{what}: {r:?}");
        }
    }
}

#[test]
fn policy_models_do_not_allocate() {
    on_big_stack(policy_models);
}

/// Seed 002's actor-critic (HQC, raw ⟨Z⟩, dense head) behind the state-bounds scaling: forward, VJP and
/// batches, with the exact estimator and trajectories, noiseless and noisy.
fn policy_models() {
    use decohere_core::model::dense_head::DenseHead;
    use decohere_core::model::scaled_input::{ScaledInput, CARTPOLE_BOUNDS};
    use decohere_core::{Hqc, Readout};
    type H = Vqc<f64, D, 16, 256>;
    let zs = [PauliString::z(0), PauliString::z(1), PauliString::z(2), PauliString::z(3)];
    let mut rng = seeded(6);
    for noise in [NoiseModel::Noiseless, NoiseModel::per_moment_depolarize(0.003).unwrap()] {
        for estimator in [Estimator::Exact, Estimator::Trajectories { count: 4 }] {
            let what = format!("{noise:?}, {estimator:?}");
            let hqc = Hqc { qubits: 4, layers: 3 }.into();
            let mut q = Box::new(H::with_circuit(hqc, Readout::Raw, &zs, noise, estimator).unwrap());
            let mut model = assert_no_alloc(&format!("building ({what})"), || {
                let head = DenseHead::actor_critic(&mut *q, 2).unwrap();
                ScaledInput::new(head, &CARTPOLE_BOUNDS).unwrap()
            });
            let mut params = vec![0.0; model.param_len()];
            model.init(&mut params, &mut rng).unwrap();
            let mut grad = vec![0.0; model.param_len()];
            let obs = [0.1, -0.4, 0.05, 0.7, -0.2, 0.3, -0.1, 1.1, 0.0, 0.2, 0.02, -0.5];
            let mut out = [0.0; 9];
            assert_no_alloc(&format!("forward ({what})"), || {
                model.forward(&params, &obs[..4], &mut out[..3], &mut rng).unwrap();
            });
            assert_no_alloc(&format!("forward_vjp ({what})"), || {
                let mut loss = |o: &[f64], d: &mut [f64]| d.copy_from_slice(&[o[0], -o[1], 0.5 * o[2]]);
                model.forward_vjp(&params, &obs[..4], &mut out[..3], &mut loss, &mut grad, &mut rng).unwrap();
            });
            assert_no_alloc(&format!("forward_batch ({what})"), || {
                model.forward_batch(&params, &obs, 3, &mut out, &mut rng).unwrap();
            });
            assert_no_alloc(&format!("forward_vjp_batch ({what})"), || {
                let mut loss = |i: usize, o: &[f64], d: &mut [f64]| d.copy_from_slice(&[o[0], -o[1], i as f64]);
                model.forward_vjp_batch(&params, &obs, 3, &mut out, &mut loss, &mut grad, &mut rng).unwrap();
            });
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// DQN agents: act, observe, update (the training loop's hot paths)
// ---------------------------------------------------------------------------------------------------------

/// Fills an off-policy agent's replay buffer (outside any measured region), then checks every per-step call;
/// `q_values_and_update` measures the agent's own Q-value query and update. New agent hot paths go here too.
fn agent_hot_paths<A: OffPolicyAgent<f64>>(
    what: &str,
    agent: &mut A,
    mut q_values_and_update: impl FnMut(&str, &mut A, &[f64]),
) {
    let mut rng = seeded(8);
    let mut obs = [0.0f64; 4];
    let mut next = [0.0f64; 4];
    let k = agent.action_count();
    for i in 0..64 {
        for x in next.iter_mut() {
            *x = uniform(&mut rng, -1.0, 1.0);
        }
        agent.observe(&obs, i % k, 0.5, &next, i % 13 == 12).unwrap();
        obs = next;
    }
    assert_no_alloc(&format!("act ({what})"), || agent.act(&obs).unwrap());
    assert_no_alloc(&format!("greedy ({what})"), || agent.greedy(&obs).unwrap());
    assert_no_alloc(&format!("observe ({what})"), || agent.observe(&obs, 1, -0.25, &next, false).unwrap());
    q_values_and_update(what, agent, &obs);
    assert_no_alloc(&format!("end_episode ({what})"), || agent.end_episode());
    // A bad observation is an error value, not an allocation.
    assert_no_alloc(&format!("act, bad input ({what})"), || assert!(agent.act(&[f64::NAN; 4]).is_err()));
}

fn dqn_hot_paths<Q: Model<f64>, const P: usize, const O: usize, const C: usize, S: ReplaySampler>(
    what: &str,
    agent: &mut Dqn<f64, Q, P, O, C, S>,
) {
    agent_hot_paths(&format!("Dqn, {what}"), agent, |what, agent, obs| {
        let mut q = [0.0f64; 2];
        assert_no_alloc(&format!("q_values ({what})"), || agent.q_values(obs, &mut q).unwrap());
        assert_no_alloc(&format!("update ({what})"), || agent.update().unwrap());
    });
}

fn dqn_config() -> DqnConfig {
    let mut c = DqnConfig::TFQ;
    c.memory = 256;
    // Updates are measured on their own below: none inside `observe` while filling the buffer.
    c.train_every = 1_000_000;
    c
}

#[test]
fn dqn_act_observe_and_update_do_not_allocate() {
    on_big_stack(dqn_act_observe_and_update);
}

fn dqn_act_observe_and_update() {
    let noise = NoiseModel::per_moment_depolarize(0.003).unwrap();
    let estimators =
        [Estimator::Exact, Estimator::Trajectories { count: 4 }, Estimator::Shots { count: 32, readout: 0.01 }];
    // Noiseless exact: the batched statevector engine.
    let cases = estimators.map(|e| (noise, e)).into_iter().chain([(NoiseModel::Noiseless, Estimator::Exact)]);
    for (noise, estimator) in cases {
        let q = Vqc4::new(SHAPE, &observables(), noise, estimator).unwrap();
        let mut agent = Box::new(Dqn::<f64, Vqc4, 128, 4, 256>::new(q, dqn_config(), 1).unwrap());
        dqn_hot_paths(&format!("VQC, {noise:?}, {estimator:?}"), &mut *agent);
    }
    let shape = MlpShape { inputs: 4, hidden: [16, 16], outputs: 2, activation: Activation::Tanh };
    let mut agent =
        Box::new(Dqn::<f64, Mlp<f64, 16>, 512, 4, 256>::new(Mlp::new(shape).unwrap(), dqn_config(), 1).unwrap());
    dqn_hot_paths("MLP", &mut *agent);
    let mut c = dqn_config();
    c.prioritized = Some(PrioritizedConfig::SCHAUL);
    let mut agent = Box::new(
        Dqn::<f64, Mlp<f64, 16>, 512, 4, 256, PrioritizedReplay<256>>::new(Mlp::new(shape).unwrap(), c, 1).unwrap(),
    );
    dqn_hot_paths("MLP, prioritized replay", &mut *agent);
}

#[test]
fn c51_act_observe_and_update_do_not_allocate() {
    on_big_stack(c51_act_observe_and_update);
}

fn c51_act_observe_and_update() {
    let c51 = |prioritized| C51Config { memory: 256, train_every: 1_000_000, prioritized, ..C51Config::SEED001 };
    fn check<Q: Model<f64>, S: ReplaySampler>(what: &str, agent: &mut C51<f64, Q, 4096, 4, 256, 128, S>) {
        agent_hot_paths(&format!("C51, {what}"), agent, |what, agent, obs| {
            let (mut q, mut p) = ([0.0f64; 2], [0.0f64; 2 * 51]);
            assert_no_alloc(&format!("q_values / distributions ({what})"), || {
                agent.q_values(obs, &mut q).unwrap();
                agent.distributions(obs, &mut p).unwrap()
            });
            assert_no_alloc(&format!("update ({what})"), || agent.update().unwrap());
        });
    }
    let mlp = || Mlp::<f64, 128>::with_hidden(4, &[16, 16, 16], 2 * 51, Activation::Relu).unwrap();
    let mut agent = Box::new(C51::<f64, _, 4096, 4, 256, 128>::new(mlp(), 2, c51(None), 1).unwrap());
    check("MLP", &mut *agent);
    let mut agent = Box::new(
        C51::<f64, _, 4096, 4, 256, 128, PrioritizedReplay<256>>::new(
            mlp(),
            2,
            c51(Some(PrioritizedConfig::SCHAUL)),
            1,
        )
        .unwrap(),
    );
    check("MLP, prioritized replay", &mut *agent);
    let noise = NoiseModel::per_moment_depolarize(0.003).unwrap();
    let vqc = Vqc4::new(SHAPE, &observables(), noise, Estimator::Exact).unwrap();
    let head = DenseHead::new(vqc, 2 * 51).unwrap();
    let mut agent = Box::new(C51::<f64, _, 4096, 4, 256, 128>::new(head, 2, c51(None), 1).unwrap());
    check("VQC under a dense head, noisy", &mut *agent);
}

// ---------------------------------------------------------------------------------------------------------
// Policy-gradient agents: act, observe, end_episode, update
// ---------------------------------------------------------------------------------------------------------

/// Fills a policy-gradient agent's rollout with a few episodes (outside any measured region), then checks
/// every per-step call, the update an `end_episode` or `observe` triggers, and an explicit update.
macro_rules! pg_hot_paths {
    ($what:expr, $agent:expr, $critic:expr) => {{
        let what: &str = $what;
        let agent = $agent;
        let mut rng = seeded(8);
        let mut obs = [0.0f64; 4];
        let mut next = [0.0f64; 4];
        for i in 0..12 {
            for x in next.iter_mut() {
                *x = uniform(&mut rng, -1.0, 1.0);
            }
            let a = agent.act(&obs).unwrap();
            agent.observe(&obs, a, 0.5, &next, i % 5 == 4, false).unwrap();
            if i % 5 == 4 {
                agent.end_episode().unwrap();
            }
            obs = next;
        }
        let mut p = [0.0f64; 2];
        let a = assert_no_alloc(&format!("act ({what})"), || agent.act(&obs).unwrap());
        assert_no_alloc(&format!("greedy / probabilities / value ({what})"), || {
            agent.probabilities(&obs, &mut p).unwrap();
            assert_eq!(agent.value(&obs).unwrap().is_some(), $critic);
            agent.greedy(&obs).unwrap()
        });
        assert_no_alloc(&format!("observe, truncated ({what})"), || {
            agent.observe(&obs, a, -0.25, &next, false, true).unwrap()
        });
        assert_no_alloc(&format!("observe, not chosen by act ({what})"), || {
            agent.observe(&next, 1, 1.0, &obs, false, false).unwrap()
        });
        assert_no_alloc(&format!("end_episode ({what})"), || agent.end_episode().unwrap());
        agent.observe(&obs, 0, 1.0, &next, true, false).unwrap();
        assert_no_alloc(&format!("update ({what})"), || agent.update().unwrap());
        assert_no_alloc(&format!("act, bad input ({what})"), || assert!(agent.act(&[f64::NAN; 4]).is_err()));
    }};
}

fn reinforce_config() -> ReinforceConfig {
    let mut c = ReinforceConfig::TFQ;
    // Updates inside end_episode are measured below, not while filling.
    c.episodes_per_batch = 100;
    c
}

fn a2c_config() -> A2cConfig {
    let mut c = A2cConfig::SEED002_QUANTUM;
    c.episodes_per_update = 100;
    c
}

fn ppo_config() -> PpoConfig {
    let mut c = PpoConfig::CLEANRL;
    c.horizon = Horizon::Steps(200);
    c
}

#[test]
fn policy_gradient_agents_do_not_allocate() {
    on_big_stack(policy_gradient_agents);
}

fn policy_gradient_agents() {
    let noise = NoiseModel::per_moment_depolarize(0.003).unwrap();
    let estimators =
        [Estimator::Exact, Estimator::Trajectories { count: 4 }, Estimator::Shots { count: 32, readout: 0.01 }];
    let cases = estimators.map(|e| (noise, e)).into_iter().chain([(NoiseModel::Noiseless, Estimator::Exact)]);
    let [o0, o1] = observables();
    let actor_critic = [o0, o1, PauliString::z(0)];
    for (noise, estimator) in cases {
        let what = format!("VQC, {noise:?}, {estimator:?}");
        let q = Vqc4::new(SHAPE, &[o0, o1], noise, estimator).unwrap();
        let mut r = Box::new(Reinforce::<f64, Vqc4, 128, 4, 256>::new(q, reinforce_config(), 1).unwrap());
        pg_hot_paths!(&format!("Reinforce, {what}"), &mut *r, false);
        let q = Vqc4::new(SHAPE, &actor_critic, noise, estimator).unwrap();
        let mut a = Box::new(A2c::<f64, Vqc4, 128, 4, 256>::new(q, a2c_config(), 1).unwrap());
        pg_hot_paths!(&format!("A2c, {what}"), &mut *a, true);
        let q = Vqc4::new(SHAPE, &actor_critic, noise, estimator).unwrap();
        let mut p = Box::new(Ppo::<f64, Vqc4, 128, 4, 256>::new(q, ppo_config(), 1).unwrap());
        pg_hot_paths!(&format!("Ppo, {what}"), &mut *p, true);
    }
    let shape = |outputs| MlpShape { inputs: 4, hidden: [16, 16], outputs, activation: Activation::Tanh };
    let mut r = Box::new(
        Reinforce::<f64, Mlp<f64, 16>, 512, 4, 256>::new(Mlp::new(shape(2)).unwrap(), reinforce_config(), 1).unwrap(),
    );
    pg_hot_paths!("Reinforce, MLP", &mut *r, false);
    let mut a =
        Box::new(A2c::<f64, Mlp<f64, 16>, 512, 4, 256>::new(Mlp::new(shape(3)).unwrap(), a2c_config(), 1).unwrap());
    pg_hot_paths!("A2c, MLP", &mut *a, true);
    // PPO's update inside observe: a rollout of 8 steps.
    let mut c = ppo_config();
    c.horizon = Horizon::Steps(8);
    c.minibatches = 2;
    let mut p = Box::new(Ppo::<f64, Mlp<f64, 16>, 512, 4, 256>::new(Mlp::new(shape(3)).unwrap(), c, 1).unwrap());
    let obs = [0.1, 0.2, -0.3, 0.4];
    for _ in 0..7 {
        let a = p.act(&obs).unwrap();
        assert!(p.observe(&obs, a, 1.0, &obs, false, false).unwrap().is_none());
    }
    let a = p.act(&obs).unwrap();
    let loss =
        assert_no_alloc("Ppo::observe with its update (MLP)", || p.observe(&obs, a, 1.0, &obs, false, false).unwrap());
    assert!(loss.is_some());
    // A REINFORCE update inside end_episode.
    let mut c = reinforce_config();
    c.episodes_per_batch = 1;
    let mut r = Box::new(Reinforce::<f64, Mlp<f64, 16>, 512, 4, 256>::new(Mlp::new(shape(2)).unwrap(), c, 1).unwrap());
    let a = r.act(&obs).unwrap();
    r.observe(&obs, a, 1.0, &obs, true, false).unwrap();
    assert!(assert_no_alloc("Reinforce::end_episode with its update (MLP)", || r.end_episode().unwrap()).is_some());
    // Continuous PPO: a Gaussian head over a noisy VQC's outputs (2 dimensions, then the value).
    let mut c = ppo_config();
    c.horizon = Horizon::Steps(6);
    let q = Vqc4::new(SHAPE, &actor_critic, noise, Estimator::Exact).unwrap();
    let head = GaussianHead::new(2, 0.0).unwrap();
    let mut g = Box::new(Ppo::<f64, Vqc4, 128, 4, 256, GaussianHead>::with_head(q, head, c, 1).unwrap());
    for _ in 0..5 {
        let a = g.act(&obs).unwrap();
        assert!(g.observe(&obs, a, 1.0, &obs, false, false).unwrap().is_none());
    }
    let a = assert_no_alloc("Gaussian Ppo::act (VQC)", || g.act(&obs).unwrap());
    let loss = assert_no_alloc("Gaussian Ppo::observe with its update (VQC)", || {
        g.observe(&obs, a, 1.0, &obs, false, false).unwrap()
    });
    assert!(loss.is_some());
    assert_no_alloc("Gaussian Ppo::greedy / end_episode (VQC)", || {
        g.greedy(&obs).unwrap();
        g.end_episode().unwrap()
    });
}
