//! Property tests of the simulator's invariants, in f64 and f32.
//!
//! - Random sequences of every gate (general unitaries included) and every channel on 1–4 qubit density
//!   matrices keep a state: trace 1, Hermitian, positive (smallest eigenvalue from a Jacobi solver below).
//! - Without noise the density matrix is |ψ⟩⟨ψ| of the statevector run, gate by gate and through circuits.
//! - Trajectory means (Pauli noise and quantum jumps) approach the exact density-matrix value; the VQC's
//!   trajectory and shot estimators approach its exact one, gradients included.
//! - Bad input is an `Err`, never a panic.

use decohere_core::model::vqc::Vqc;
use decohere_core::model::Model;
use decohere_core::sim::circuit::MAX_UNITARIES;
use decohere_core::sim::complex::{c, modulus, Mat2, C};
use decohere_core::sim::reupload::Reupload;
use decohere_core::sim::rng::{seeded, uniform, DefaultRng, Rng};
use decohere_core::{
    Angle, Channel, Circuit, DensityMatrix, Encoding, Error, Estimator, Gate, GateKind, NoiseModel, PauliString,
    QuantumState, Real, StateVector,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

// ---------------------------------------------------------------------------------------------------------
// Random operations
// ---------------------------------------------------------------------------------------------------------

/// A channel with its parameters (kept in f64 so one generated case serves both scalar types).
#[derive(Clone, Copy, Debug)]
enum Noise {
    Depolarize(f64),
    AmplitudeDamp(f64),
    PhaseDamp(f64),
    BitFlip(f64),
    /// Probabilities in 64ths, so they are exact in f32 and f64 and the sum ≤ 1 holds exactly.
    Pauli(u8, u8, u8),
    Depolarize2(f64),
}

/// One operation on a register; qubits are already reduced below `n` (and distinct for two-qubit ones).
#[derive(Clone, Copy, Debug)]
enum Step {
    Gate {
        kind: GateKind,
        qubits: [usize; 2],
        angle: f64,
    },
    /// `e^{iα} RZ(β) RY(γ) RZ(δ)`: every single-qubit unitary.
    Unitary {
        qubit: usize,
        euler: [f64; 4],
    },
    Noise {
        noise: Noise,
        qubits: [usize; 2],
    },
}

const KINDS: [GateKind; 12] = [
    GateKind::Rx,
    GateKind::Ry,
    GateKind::Rz,
    GateKind::H,
    GateKind::X,
    GateKind::Y,
    GateKind::Z,
    GateKind::S,
    GateKind::U,
    GateKind::Cz,
    GateKind::Cnot,
    GateKind::CPhase,
];

/// The raw draw behind a step: which operation, two qubit seeds, three probabilities, four angles.
type Raw = (u8, usize, usize, [f64; 3], [u8; 3], [f64; 4]);

/// Maps a raw draw to a step on `n` qubits. `sel` picks among the 12 gates and (if `noise`) the 6 channels.
fn step_from(n: usize, raw: Raw, noise: bool) -> Step {
    let (sel, a, b, x, grid, euler) = raw;
    let choices = if noise { 18 } else { 12 };
    let mut sel = sel as usize % choices;
    let a = a % n;
    let pair = if n >= 2 { [a, (a + 1 + b % (n - 1)) % n] } else { [a, a] };
    let two_qubit = matches!(sel, 9..=11 | 17);
    if two_qubit && n == 1 {
        // One qubit: a general unitary or a single-qubit channel instead.
        sel = if sel == 17 { 12 } else { 8 };
    }
    let qubits = if matches!(sel, 9..=11 | 17) { pair } else { [a, a] };
    match sel {
        8 => Step::Unitary { qubit: a, euler },
        0..=11 => Step::Gate { kind: KINDS[sel], qubits, angle: euler[0] },
        _ => {
            let (i, j, k) = (grid[0].min(64), grid[1], grid[2]);
            let j = j.min(64 - i);
            let k = k.min(64 - i - j);
            let noise = match sel {
                12 => Noise::Depolarize(0.75 * x[0]),
                13 => Noise::AmplitudeDamp(x[0]),
                14 => Noise::PhaseDamp(x[0]),
                15 => Noise::BitFlip(x[0]),
                16 => Noise::Pauli(i, j, k),
                _ => Noise::Depolarize2(15.0 / 16.0 * x[0]),
            };
            Step::Noise { noise, qubits }
        }
    }
}

/// A probability in [0, 1] with its edges drawn often.
fn probability() -> impl Strategy<Value = f64> {
    prop_oneof![4 => 0.0..=1.0f64, 1 => Just(0.0), 1 => Just(1.0), 1 => 0.0..1e-3f64]
}

fn raw() -> impl Strategy<Value = Raw> {
    (
        any::<u8>(),
        any::<usize>(),
        any::<usize>(),
        [probability(), probability(), probability()],
        [0u8..=64, 0u8..=64, 0u8..=64],
        [-10.0..10.0f64, -10.0..10.0f64, -10.0..10.0f64, -10.0..10.0f64],
    )
}

/// The same draws from the crate's own RNG, for the 10⁴-step runs (too long to shrink usefully).
fn raw_from_rng(rng: &mut DefaultRng) -> Raw {
    let p = |rng: &mut DefaultRng| -> f64 {
        match rng.next_u32() % 8 {
            0 => 0.0,
            1 => 1.0,
            _ => uniform(rng, 0.0, 1.0),
        }
    };
    let g = |rng: &mut DefaultRng| (rng.next_u32() % 65) as u8;
    let a = |rng: &mut DefaultRng| uniform::<f64, _>(rng, -10.0, 10.0);
    (
        (rng.next_u32() % 18) as u8,
        rng.next_u64() as usize,
        rng.next_u64() as usize,
        [p(rng), p(rng), p(rng)],
        [g(rng), g(rng), g(rng)],
        [a(rng), a(rng), a(rng), a(rng)],
    )
}

fn unitary<T: Real>(euler: [f64; 4]) -> Mat2<T> {
    let [alpha, beta, gamma, delta] = euler;
    let ph = |phi: f64, r: f64| C::new(r * phi.cos(), r * phi.sin());
    let (s, co) = (gamma / 2.0).sin_cos();
    let m: [[C<f64>; 2]; 2] = [
        [ph(alpha - (beta + delta) / 2.0, co), ph(alpha - (beta - delta) / 2.0, -s)],
        [ph(alpha + (beta - delta) / 2.0, s), ph(alpha + (beta + delta) / 2.0, co)],
    ];
    m.map(|row| row.map(|z| c(T::of(z.re), T::of(z.im))))
}

fn channel<T: Real>(noise: Noise) -> Channel<T> {
    let r = match noise {
        Noise::Depolarize(p) => Channel::depolarize(T::of(p)),
        Noise::AmplitudeDamp(g) => Channel::amplitude_damp(T::of(g)),
        Noise::PhaseDamp(g) => Channel::phase_damp(T::of(g)),
        Noise::BitFlip(p) => Channel::bit_flip(T::of(p)),
        Noise::Pauli(i, j, k) => {
            let f = |v: u8| T::of(v as f64 / 64.0);
            Channel::pauli(f(i), f(j), f(k))
        }
        Noise::Depolarize2(p) => Channel::depolarize2(T::of(p)),
    };
    r.unwrap_or_else(|e| panic!("a valid channel {noise:?} was rejected: {e}"))
}

/// The gate of a gate step and its qubit list.
fn gate<T: Real>(step: &Step) -> Option<(Gate<T>, [usize; 2], usize)> {
    let ident = [[c(T::one(), T::zero()), c(T::zero(), T::zero())], [c(T::zero(), T::zero()), c(T::one(), T::zero())]];
    match *step {
        Step::Gate { kind, qubits, angle } => Some((kind.resolve(T::of(angle), &ident), qubits, kind.arity())),
        Step::Unitary { qubit, euler } => Some((Gate::Single(unitary(euler)), [qubit, qubit], 1)),
        Step::Noise { .. } => None,
    }
}

/// Applies a step through the checked public API (`QuantumState::apply`, `DensityMatrix::apply_channel`).
fn apply_dm<T: Real, const D: usize>(rho: &mut DensityMatrix<T, D>, step: &Step) {
    if let Some((g, q, arity)) = gate::<T>(step) {
        rho.apply(&g, &q[..arity]).unwrap();
    } else if let Step::Noise { noise, qubits } = *step {
        let ch = channel::<T>(noise);
        rho.apply_channel(&ch, &qubits[..ch.arity()]).unwrap();
    }
}

fn apply_sv<T: Real, const D: usize>(psi: &mut StateVector<T, D>, step: &Step) {
    let (g, q, arity) = gate::<T>(step).expect("statevectors take gates only");
    psi.apply(&g, &q[..arity]).unwrap();
}

// ---------------------------------------------------------------------------------------------------------
// A small Hermitian eigen solver: the real symmetric embedding [[A, −B], [B, A]] of H = A + iB, cyclic Jacobi.
// Each eigenvalue of H appears twice.
// ---------------------------------------------------------------------------------------------------------

fn symmetric_eigenvalues(mut a: Vec<Vec<f64>>) -> Vec<f64> {
    let n = a.len();
    let frob: f64 = a.iter().flatten().map(|x| x * x).sum();
    for _sweep in 0..64 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off <= 1e-32 * frob.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p][q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let cs = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * cs;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = cs * akp - sn * akq;
                    row[q] = sn * akp + cs * akq;
                }
                let (top, bottom) = a.split_at_mut(q);
                for (x, y) in top[p].iter_mut().zip(bottom[0].iter_mut()) {
                    let (apk, aqk) = (*x, *y);
                    *x = cs * apk - sn * aqk;
                    *y = sn * apk + cs * aqk;
                }
            }
        }
    }
    let mut ev: Vec<f64> = (0..n).map(|i| a[i][i]).collect();
    ev.sort_by(f64::total_cmp);
    ev
}

/// Eigenvalues of the Hermitian part of a D×D complex matrix, ascending, each listed once.
fn hermitian_eigenvalues<T: Real, const D: usize>(m: &[[C<T>; D]; D]) -> Vec<f64> {
    let mut e = vec![vec![0.0; 2 * D]; 2 * D];
    for i in 0..D {
        for j in 0..D {
            // Symmetrise first: the solver sees the Hermitian part; the defect is checked separately.
            let re = 0.5 * (m[i][j].re.as_f64() + m[j][i].re.as_f64());
            let im = 0.5 * (m[i][j].im.as_f64() - m[j][i].im.as_f64());
            e[i][j] = re;
            e[i + D][j + D] = re;
            e[i][j + D] = -im;
            e[i + D][j] = im;
        }
    }
    symmetric_eigenvalues(e).into_iter().step_by(2).collect()
}

#[test]
fn eigen_solver_is_right_on_known_spectra() {
    // |ψ⟩⟨ψ| of a complex ψ has spectrum {0, 0, 0, 1}; a diagonal matrix is its own spectrum.
    let mut psi = StateVector::<f64, 4>::new();
    psi.apply(&Gate::Single(unitary([0.3, 1.1, 2.0, -0.7])), &[0]).unwrap();
    psi.apply(&GateKind::Cnot.resolve(0.0, &unitary([0.0; 4])), &[0, 1]).unwrap();
    psi.apply(&GateKind::S.resolve(0.0, &unitary([0.0; 4])), &[1]).unwrap();
    let ev = hermitian_eigenvalues(DensityMatrix::from_statevector(&psi).entries());
    for (got, want) in ev.iter().zip([0.0, 0.0, 0.0, 1.0]) {
        assert!((got - want).abs() < 1e-14, "{ev:?}");
    }
    // A rotated mixture: U diag(0.1, 0.2, 0.3, 0.4) U† via gates on a classical mixture.
    let mut rho = DensityMatrix::<f64, 4>::maximally_mixed();
    rho.apply_channel(&Channel::amplitude_damp(0.6).unwrap(), &[0]).unwrap();
    rho.apply_channel(&Channel::amplitude_damp(0.2).unwrap(), &[1]).unwrap();
    let diag: Vec<f64> = {
        let mut d: Vec<f64> = (0..4).map(|i| rho.entries()[i][i].re).collect();
        d.sort_by(f64::total_cmp);
        d
    };
    rho.apply(&Gate::Single(unitary([0.1, 0.4, 1.3, 0.2])), &[0]).unwrap();
    rho.apply(&GateKind::Cnot.resolve(0.0, &unitary([0.0; 4])), &[0, 1]).unwrap();
    rho.apply(&Gate::Single(unitary([-0.5, 2.4, 0.9, 1.7])), &[1]).unwrap();
    let ev = hermitian_eigenvalues(rho.entries());
    for (got, want) in ev.iter().zip(&diag) {
        assert!((got - want).abs() < 1e-14, "{ev:?} vs {diag:?}");
    }
}

// ---------------------------------------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------------------------------------

/// Tolerances of one scalar type.
#[derive(Clone, Copy)]
struct Tol {
    /// Trace and Hermiticity.
    state: f64,
    /// Smallest eigenvalue ≥ −positive.
    positive: f64,
    /// Density matrix vs |ψ⟩⟨ψ|.
    pure: f64,
}

const F64: Tol = Tol { state: 1e-12, positive: 1e-10, pure: 1e-12 };
const F32: Tol = Tol { state: 1e-5, positive: 1e-5, pure: 1e-5 };

fn check_state<T: Real, const D: usize>(rho: &DensityMatrix<T, D>, tol: Tol, what: &str) -> Result<(), TestCaseError> {
    let tr = rho.trace();
    prop_assert!(
        (tr.re.as_f64() - 1.0).abs() <= tol.state && tr.im.as_f64().abs() <= tol.state,
        "{what}: trace {tr:?}"
    );
    let h = rho.hermiticity_defect().as_f64();
    prop_assert!(h <= tol.state, "{what}: hermiticity defect {h:e}");
    let ev = hermitian_eigenvalues(rho.entries());
    prop_assert!(ev[0] >= -tol.positive, "{what}: smallest eigenvalue {:e} (spectrum {ev:?})", ev[0]);
    prop_assert!(*ev.last().unwrap() <= 1.0 + tol.positive, "{what}: largest eigenvalue {:e}", ev.last().unwrap());
    Ok(())
}

fn random_ops_keep_a_state<T: Real, const D: usize>(raws: &[Raw], tol: Tol) -> Result<(), TestCaseError> {
    let n = DensityMatrix::<T, D>::QUBITS;
    let mut rho = DensityMatrix::<T, D>::new();
    for (i, r) in raws.iter().enumerate() {
        apply_dm(&mut rho, &step_from(n, *r, true));
        if i % 50 == 49 {
            check_state(&rho, tol, &format!("after {} ops", i + 1))?;
        }
    }
    check_state(&rho, tol, "at the end")
}

fn long_run<T: Real, const D: usize>(seed: u64, steps: usize, tol: Tol) {
    let n = DensityMatrix::<T, D>::QUBITS;
    let mut rng = seeded(seed);
    let mut rho = DensityMatrix::<T, D>::new();
    for i in 0..steps {
        let step = step_from(n, raw_from_rng(&mut rng), true);
        apply_dm(&mut rho, &step);
        if (i + 1) % 1000 == 0 {
            if let Err(e) = check_state(&rho, tol, &format!("n = {n}, after {} ops", i + 1)) {
                panic!("{e}");
            }
        }
    }
}

fn max_distance<T: Real, const D: usize>(a: &[[C<T>; D]; D], b: &[[C<T>; D]; D]) -> f64 {
    a.iter().flatten().zip(b.iter().flatten()).map(|(x, y)| modulus(*x - *y).as_f64()).fold(0.0, f64::max)
}

fn noiseless_is_pure<T: Real, const D: usize>(raws: &[Raw], tol: Tol) -> Result<(), TestCaseError> {
    let n = DensityMatrix::<T, D>::QUBITS;
    let steps: Vec<Step> = raws.iter().map(|r| step_from(n, *r, false)).collect();
    // Gate by gate through the checked API.
    let mut psi = StateVector::<T, D>::new();
    let mut rho = DensityMatrix::<T, D>::new();
    for s in &steps {
        apply_sv(&mut psi, s);
        apply_dm(&mut rho, s);
    }
    let pure = DensityMatrix::from_statevector(&psi);
    let d = max_distance(rho.entries(), pure.entries());
    prop_assert!(d <= tol.pure, "gate by gate: |ρ − |ψ⟩⟨ψ|| = {d:e}");

    // The same gates as a circuit (moment-packed, angles alternately fixed and trainable), run on both
    // representations and through run_density without noise.
    let mut circuit = Circuit::<T, 256>::new(n).unwrap();
    let mut params = Vec::new();
    let mut kept = Vec::new();
    for s in &steps {
        match *s {
            Step::Gate { kind, qubits, angle } => {
                let a = if params.len() % 2 == 0 && kind.has_angle() {
                    params.push(T::of(angle));
                    Angle::Param((params.len() - 1) as u16)
                } else {
                    Angle::Fixed(T::of(angle))
                };
                circuit.append(kind, &qubits[..kind.arity()], a).unwrap();
            }
            Step::Unitary { qubit, euler } => {
                // Beyond the unitary table's capacity the circuit must refuse, and we leave the gate out.
                match circuit.append_unitary(qubit, unitary(euler)) {
                    Ok(()) => {}
                    Err(e) => {
                        prop_assert_eq!(e, Error::CapacityExceeded { capacity: MAX_UNITARIES });
                        continue;
                    }
                }
            }
            Step::Noise { .. } => unreachable!(),
        }
        kept.push(*s);
    }
    let mut psi_direct = StateVector::<T, D>::new();
    for s in &kept {
        apply_sv(&mut psi_direct, s);
    }
    let mut psi_c = StateVector::<T, D>::new();
    circuit.run(&mut psi_c, &params, &[]).unwrap();
    let mut rho_c = DensityMatrix::<T, D>::new();
    circuit.run(&mut rho_c, &params, &[]).unwrap();
    let mut rho_n = DensityMatrix::<T, D>::new();
    circuit.run_density(&mut rho_n, &params, &[], &NoiseModel::Noiseless).unwrap();
    let amp = psi_c
        .amplitudes()
        .iter()
        .zip(psi_direct.amplitudes())
        .map(|(x, y)| modulus(*x - *y).as_f64())
        .fold(0.0, f64::max);
    prop_assert!(amp <= tol.pure, "circuit vs gate-by-gate statevector: {amp:e}");
    let pure = DensityMatrix::from_statevector(&psi_c);
    let d1 = max_distance(rho_c.entries(), pure.entries());
    let d2 = max_distance(rho_n.entries(), pure.entries());
    prop_assert!(d1 <= tol.pure && d2 <= tol.pure, "circuit: run {d1:e}, run_density(Noiseless) {d2:e}");
    Ok(())
}

/// Dispatches a generic check on the qubit count `n ∈ 1..=4`.
macro_rules! on_qubits {
    ($n:expr, $f:ident::<$t:ty>($($arg:expr),*)) => {
        match $n {
            1 => $f::<$t, 2>($($arg),*),
            2 => $f::<$t, 4>($($arg),*),
            3 => $f::<$t, 8>($($arg),*),
            _ => $f::<$t, 16>($($arg),*),
        }
    };
}

macro_rules! state_properties {
    ($name:ident, $t:ty, $tol:expr) => {
        mod $name {
            use super::*;

            proptest! {
                #![proptest_config(Config { cases: 256, failure_persistence: None, ..Config::default() })]

                #[test]
                fn random_channels_and_gates_keep_trace_hermiticity_and_positivity(
                    n in 1usize..=4,
                    raws in proptest::collection::vec(raw(), 0..400),
                ) {
                    on_qubits!(n, random_ops_keep_a_state::<$t>(&raws, $tol))?;
                }

                #[test]
                fn noiseless_density_matrix_is_the_pure_state(
                    n in 1usize..=4,
                    raws in proptest::collection::vec(raw(), 0..120),
                ) {
                    on_qubits!(n, noiseless_is_pure::<$t>(&raws, $tol))?;
                }
            }

            #[test]
            fn ten_thousand_random_operations_keep_a_state() {
                for n in 1..=4 {
                    on_qubits!(n, long_run::<$t>(1000 + n as u64, 10_000, $tol));
                }
            }
        }
    };
}

state_properties!(f64_states, f64, F64);
state_properties!(f32_states, f32, F32);

// ---------------------------------------------------------------------------------------------------------
// Trajectories → density matrix
// ---------------------------------------------------------------------------------------------------------

/// Deterministic proptest runs for the statistical properties: a 4σ bound fails by chance now and then over
/// many random cases; a fixed seed makes a pass or a failure reproducible.
fn statistical(cases: u32) -> Config {
    Config { cases, failure_persistence: None, rng_seed: RngSeed::Fixed(20_240_003), ..Config::default() }
}

const TRAJ_QUBITS: usize = 3;
const TRAJ_D: usize = 8;

fn gate_circuit(raws: &[Raw]) -> Circuit<f64, 64> {
    let mut c = Circuit::new(TRAJ_QUBITS).unwrap();
    for r in raws {
        match step_from(TRAJ_QUBITS, *r, false) {
            Step::Gate { kind, qubits, angle } => c.append(kind, &qubits[..kind.arity()], Angle::Fixed(angle)).unwrap(),
            Step::Unitary { qubit, euler } => {
                let _ = c.append_unitary(qubit, unitary(euler));
            }
            Step::Noise { .. } => unreachable!(),
        }
    }
    c
}

fn trajectory_noise_models() -> Vec<(&'static str, NoiseModel<f64>)> {
    vec![
        ("per-moment pauli", NoiseModel::PerMoment(Channel::pauli(0.04, 0.03, 0.06).unwrap())),
        ("per-moment amplitude_damp", NoiseModel::PerMoment(Channel::amplitude_damp(0.08).unwrap())),
        ("per-moment phase_damp", NoiseModel::PerMoment(Channel::phase_damp(0.12).unwrap())),
        ("per-moment bit_flip", NoiseModel::PerMoment(Channel::bit_flip(0.05).unwrap())),
        (
            "per-gate depolarize + depolarize2",
            NoiseModel::per_gate(Channel::depolarize(0.05).unwrap(), Some(Channel::depolarize2(0.1).unwrap())).unwrap(),
        ),
        ("per-gate amplitude_damp", NoiseModel::per_gate(Channel::amplitude_damp(0.1).unwrap(), None).unwrap()),
    ]
}

fn observables() -> [PauliString; 3] {
    [PauliString::z(0), PauliString::parse("X1Y2").unwrap(), PauliString::parse("Z0Z2").unwrap()]
}

/// Means over `r` trajectories and the exact values of [`observables`].
fn trajectory_vs_exact(c: &Circuit<f64, 64>, noise: &NoiseModel<f64>, r: usize, seed: u64) -> ([f64; 3], [f64; 3]) {
    let mut rho = DensityMatrix::<f64, TRAJ_D>::new();
    c.run_density(&mut rho, &[], &[], noise).unwrap();
    let obs = observables();
    let exact = obs.map(|o| rho.expectation(&o).unwrap());
    let mut rng = seeded(seed);
    let mut psi = StateVector::<f64, TRAJ_D>::new();
    let mut sum = [0.0; 3];
    for _ in 0..r {
        c.run_trajectory(&mut psi, &[], &[], noise, &mut rng, None).unwrap();
        let norm: f64 = psi.amplitudes().iter().map(|a| a.norm_sqr()).sum();
        assert!((norm - 1.0).abs() < 1e-12, "a trajectory left the unit sphere: {norm}");
        for (s, o) in sum.iter_mut().zip(&obs) {
            *s += psi.expectation(o).unwrap();
        }
    }
    (sum.map(|s| s / r as f64), exact)
}

proptest! {
    #![proptest_config(statistical(32))]

    #[test]
    fn trajectory_means_approach_the_density_matrix(
        raws in proptest::collection::vec(raw(), 4..30),
        seed in any::<u64>(),
    ) {
        let c = gate_circuit(&raws);
        const R: usize = 400;
        let bound = 4.0 / (R as f64).sqrt();
        for (name, noise) in trajectory_noise_models() {
            let (mean, exact) = trajectory_vs_exact(&c, &noise, R, seed);
            for k in 0..3 {
                prop_assert!(
                    (mean[k] - exact[k]).abs() <= bound,
                    "{name}, {}: trajectory mean {} vs exact {} (bound {bound})",
                    observables()[k], mean[k], exact[k]
                );
            }
        }
    }
}

/// With many trajectories the bound is tight enough to see a wrong jump rule: the noise here moves the
/// expectations far more than the bound.
#[test]
fn many_trajectories_converge_tightly() {
    let mut rng = seeded(11);
    let raws: Vec<Raw> = (0..24).map(|_| raw_from_rng(&mut rng)).collect();
    let c = gate_circuit(&raws);
    let mut rho = DensityMatrix::<f64, TRAJ_D>::new();
    c.run_density(&mut rho, &[], &[], &NoiseModel::Noiseless).unwrap();
    let clean = observables().map(|o| rho.expectation(&o).unwrap());
    const R: usize = 20_000;
    let bound = 4.0 / (R as f64).sqrt();
    let mut moved = 0.0f64;
    for (name, noise) in trajectory_noise_models() {
        let (mean, exact) = trajectory_vs_exact(&c, &noise, R, 5);
        for k in 0..3 {
            moved = moved.max((exact[k] - clean[k]).abs());
            assert!(
                (mean[k] - exact[k]).abs() <= bound,
                "{name}, {}: mean {} vs exact {} (bound {bound})",
                observables()[k],
                mean[k],
                exact[k]
            );
        }
    }
    assert!(moved > 5.0 * bound, "the noise should matter here: largest shift {moved}");
}

// ---------------------------------------------------------------------------------------------------------
// VQC estimators
// ---------------------------------------------------------------------------------------------------------

type Vqc4 = Vqc<f64, 16, 48, 128>;
const SHAPE: Reupload = Reupload { qubits: 4, layers: 5, encoding: Encoding::Tanh };

fn vqc(noise: NoiseModel<f64>, estimator: Estimator) -> Box<Vqc4> {
    let obs = [PauliString::parse("Z0Z1").unwrap(), PauliString::parse("Z2Z3").unwrap(), PauliString::z(1)];
    Box::new(Vqc4::new(SHAPE, &obs, noise, estimator).unwrap())
}

fn vqc_noises() -> Vec<(&'static str, NoiseModel<f64>)> {
    vec![
        ("noiseless", NoiseModel::Noiseless),
        ("per-moment depolarize(0.01)", NoiseModel::per_moment_depolarize(0.01).unwrap()),
        ("per-moment amplitude_damp(0.02)", NoiseModel::PerMoment(Channel::amplitude_damp(0.02).unwrap())),
    ]
}

proptest! {
    #![proptest_config(statistical(6))]

    #[test]
    fn vqc_trajectory_and_shot_estimates_approach_exact(
        seed in any::<u64>(),
        obs in [-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64],
    ) {
        const R: u32 = 400;
        const S: u32 = 2000;
        const READOUT: f64 = 0.03;
        let mut rng = seeded(seed);
        for (name, noise) in vqc_noises() {
            let mut exact_model = vqc(noise, Estimator::Exact);
            let mut params = vec![0.0; exact_model.param_len()];
            exact_model.init(&mut params, &mut rng).unwrap();
            let mut exact = [0.0; 3];
            exact_model.expectations(&params, &obs, &mut exact, &mut rng).unwrap();
            let mut q_exact = [0.0; 3];
            exact_model.forward(&params, &obs, &mut q_exact, &mut rng).unwrap();

            let mut traj = vqc(noise, Estimator::Trajectories { count: R });
            let mut e = [0.0; 3];
            traj.expectations(&params, &obs, &mut e, &mut rng).unwrap();
            let mut q = [0.0; 3];
            traj.forward(&params, &obs, &mut q, &mut rng).unwrap();
            let bound = 4.0 / (R as f64).sqrt();
            for a in 0..3 {
                prop_assert!((e[a] - exact[a]).abs() <= bound, "{name}: trajectories ⟨O{a}⟩ {} vs {}", e[a], exact[a]);
                // Q = (⟨O⟩ + 1)/2 · w with w = 1 (init): half the bound.
                prop_assert!((q[a] - q_exact[a]).abs() <= bound / 2.0, "{name}: trajectories Q{a} {} vs {}", q[a], q_exact[a]);
            }

            let mut shots = vqc(noise, Estimator::Shots { count: S, readout: 0.0 });
            shots.expectations(&params, &obs, &mut e, &mut rng).unwrap();
            shots.forward(&params, &obs, &mut q, &mut rng).unwrap();
            let bound = 4.0 / (S as f64).sqrt();
            for a in 0..3 {
                prop_assert!((e[a] - exact[a]).abs() <= bound, "{name}: shots ⟨O{a}⟩ {} vs {}", e[a], exact[a]);
                prop_assert!((q[a] - q_exact[a]).abs() <= bound / 2.0, "{name}: shots Q{a} {} vs {}", q[a], q_exact[a]);
            }

            // Readout error scales a k-qubit parity by (1 − 2r)^k.
            let mut noisy_readout = vqc(noise, Estimator::Shots { count: S, readout: READOUT });
            noisy_readout.expectations(&params, &obs, &mut e, &mut rng).unwrap();
            for (a, k) in [2, 2, 1].into_iter().enumerate() {
                let want = exact[a] * (1.0 - 2.0 * READOUT).powi(k);
                prop_assert!((e[a] - want).abs() <= bound, "{name}: readout ⟨O{a}⟩ {} vs {}", e[a], want);
            }
        }
    }

    /// The gradients of the stochastic estimators are unbiased: per trajectory (or per shifted shot estimate)
    /// each ∂⟨O⟩/∂θ is bounded by 1 (and by |s|·1 for an input scale λ), so the means sit within 4/√R.
    #[test]
    fn vqc_stochastic_gradients_approach_the_exact_gradient(
        seed in any::<u64>(),
        obs in [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64],
    ) {
        const R: u32 = 400;
        const S: u32 = 4000;
        let dout = [0.6, -0.3, 0.1];
        let mut loss = |_: &[f64], d: &mut [f64]| d.copy_from_slice(&dout);
        let mut rng = seeded(seed);
        for (name, noise) in vqc_noises() {
            let mut exact_model = vqc(noise, Estimator::Exact);
            let n = exact_model.param_len();
            let mut params = vec![0.0; n];
            exact_model.init(&mut params, &mut rng).unwrap();
            let mut out = [0.0; 3];
            let mut g_exact = vec![0.0; n];
            exact_model.forward_vjp(&params, &obs, &mut out, &mut loss, &mut g_exact, &mut rng).unwrap();
            // Each gradient entry is a sum over outputs of |dout_a|·|w_a|/2·|∂⟨O_a⟩/∂θ|, and a λ picks up |s|.
            let scale: f64 = dout.iter().map(|d: &f64| d.abs() * 0.5).sum::<f64>();
            let s_max = obs.iter().fold(1.0f64, |m, s| m.max(s.abs()));

            if noise.is_pauli() {
                let mut traj = vqc(noise, Estimator::Trajectories { count: R });
                let mut g = vec![0.0; n];
                traj.forward_vjp(&params, &obs, &mut out, &mut loss, &mut g, &mut rng).unwrap();
                let bound = 4.0 * scale * s_max / (R as f64).sqrt();
                for i in 0..n {
                    prop_assert!((g[i] - g_exact[i]).abs() <= bound, "{name}: trajectory gradient [{i}] {} vs {}", g[i], g_exact[i]);
                }
            } else {
                // Quantum jumps are not replayable: an error, not a panic or a wrong gradient.
                let mut traj = vqc(noise, Estimator::Trajectories { count: 4 });
                let mut g = vec![0.0; n];
                let r = traj.forward_vjp(&params, &obs, &mut out, &mut loss, &mut g, &mut rng);
                prop_assert_eq!(r, Err(Error::UnsupportedChannel), "{}", name);
            }

            let mut shots = vqc(noise, Estimator::Shots { count: S, readout: 0.0 });
            let mut g = vec![0.0; n];
            shots.forward_vjp(&params, &obs, &mut out, &mut loss, &mut g, &mut rng).unwrap();
            // ½(f₊ − f₋) of two independent S-shot estimates, each of a ±1 variable: sd ≤ √(½/S) per output.
            let bound = 4.0 * scale * s_max * (0.5 / S as f64).sqrt() + 4.0 * 0.5 * dout.iter().map(|d| d.abs()).sum::<f64>() / (S as f64).sqrt();
            for i in 0..n {
                prop_assert!((g[i] - g_exact[i]).abs() <= bound, "{name}: shot gradient [{i}] {} vs {}", g[i], g_exact[i]);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// Errors, not panics
// ---------------------------------------------------------------------------------------------------------

fn channel_constructors_reject<T: Real>() {
    let bad = |r: decohere_core::Result<Channel<T>>, what: &str| match r {
        Err(Error::ProbabilityOutOfRange { .. }) => {}
        other => panic!("{what}: expected ProbabilityOutOfRange, got {other:?}"),
    };
    let nan = T::nan();
    let inf = T::infinity();
    for p in [T::of(-0.1), T::of(0.8), nan, inf, -inf] {
        bad(Channel::depolarize(p), "depolarize");
    }
    for g in [T::of(-0.1), T::of(1.1), nan] {
        bad(Channel::amplitude_damp(g), "amplitude_damp");
        bad(Channel::phase_damp(g), "phase_damp");
        bad(Channel::bit_flip(g), "bit_flip");
    }
    bad(Channel::pauli(T::of(0.5), T::of(0.4), T::of(0.2)), "pauli sum > 1");
    bad(Channel::pauli(T::of(-0.1), T::of(0.4), T::of(0.2)), "pauli negative");
    bad(Channel::pauli(T::zero(), nan, T::zero()), "pauli NaN");
    for p in [T::of(0.95), T::of(-1e-9), nan] {
        bad(Channel::depolarize2(p), "depolarize2");
    }
    // The edges are allowed.
    assert!(Channel::depolarize(T::of(0.75)).is_ok());
    assert!(Channel::depolarize2(T::of(15.0 / 16.0)).is_ok());
    assert!(Channel::amplitude_damp(T::one()).is_ok());
    assert!(Channel::pauli(T::of(0.25), T::of(0.25), T::of(0.5)).is_ok());
    // Channels built by hand are re-checked where they are used.
    let hand = Channel::Depolarize { p: T::of(0.8) };
    assert!(hand.validate().is_err());
    let mut rho = DensityMatrix::<T, 4>::new();
    assert!(matches!(rho.apply_channel(&hand, &[0]), Err(Error::ProbabilityOutOfRange { .. })));
    let c = Circuit::<T, 8>::new(2).unwrap();
    assert!(c.run_density(&mut rho, &[], &[], &NoiseModel::PerMoment(hand)).is_err());
    assert!(NoiseModel::per_moment_depolarize(T::of(0.8)).is_err());
    assert_eq!(
        c.run_density(&mut rho, &[], &[], &NoiseModel::PerMoment(Channel::depolarize2(T::of(0.1)).unwrap())),
        Err(Error::UnsupportedChannel)
    );
    assert_eq!(
        NoiseModel::per_gate(Channel::depolarize(T::of(0.1)).unwrap(), Some(Channel::depolarize(T::of(0.1)).unwrap())),
        Err(Error::UnsupportedChannel)
    );
}

fn qubit_indices_are_checked<T: Real>() {
    let u = [[c(T::one(), T::zero()), c(T::zero(), T::zero())], [c(T::zero(), T::zero()), c(T::one(), T::zero())]];
    let rx = GateKind::Rx.resolve(T::of(0.3), &u);
    let cz = GateKind::Cz.resolve(T::zero(), &u);
    let mut psi = StateVector::<T, 4>::new();
    let mut rho = DensityMatrix::<T, 4>::new();
    let oob = Error::QubitOutOfRange { qubit: 2, qubits: 2 };
    assert_eq!(psi.apply(&rx, &[2]), Err(oob));
    assert_eq!(rho.apply(&rx, &[2]), Err(oob));
    assert_eq!(psi.apply(&cz, &[0, 2]), Err(oob));
    assert_eq!(rho.apply(&cz, &[2, 0]), Err(oob));
    assert!(rho.apply(&rx, &[usize::MAX]).is_err());
    assert_eq!(rho.apply(&cz, &[1, 1]), Err(Error::RepeatedQubit { qubit: 1 }));
    assert!(matches!(rho.apply(&rx, &[0, 1]), Err(Error::LengthMismatch { .. })));
    assert!(matches!(psi.apply(&cz, &[0]), Err(Error::LengthMismatch { .. })));

    let dep = Channel::depolarize(T::of(0.1)).unwrap();
    let dep2 = Channel::depolarize2(T::of(0.1)).unwrap();
    assert_eq!(rho.apply_channel(&dep, &[2]), Err(oob));
    assert_eq!(rho.apply_channel(&dep2, &[0, 2]), Err(oob));
    assert_eq!(rho.apply_channel(&dep2, &[0, 0]), Err(Error::RepeatedQubit { qubit: 0 }));
    assert!(matches!(rho.apply_channel(&dep2, &[0]), Err(Error::LengthMismatch { .. })));
    assert!(rho.expectation(&PauliString::z(2)).is_err());
    assert!(rho.probabilities(&mut [T::zero(); 3]).is_err());
    // Nothing was applied by the failed calls.
    assert_eq!(rho, DensityMatrix::new());
    assert_eq!(psi, StateVector::new());

    let mut circuit = Circuit::<T, 4>::new(2).unwrap();
    assert_eq!(circuit.append(GateKind::Rx, &[2], Angle::Fixed(T::zero())), Err(oob));
    assert_eq!(
        circuit.append(GateKind::Cnot, &[1, 5], Angle::Fixed(T::zero())),
        Err(Error::QubitOutOfRange { qubit: 5, qubits: 2 })
    );
    assert_eq!(circuit.append_unitary(3, u), Err(Error::QubitOutOfRange { qubit: 3, qubits: 2 }));
    assert_eq!(circuit.append(GateKind::Rx, &[0], Angle::Fixed(T::nan())), Err(Error::NonFinite));
    assert!(circuit.append(GateKind::U, &[0], Angle::Fixed(T::zero())).is_err());
    assert_eq!(circuit.ops().len(), 0);
    for _ in 0..4 {
        circuit.append(GateKind::H, &[0], Angle::Fixed(T::zero())).unwrap();
    }
    assert_eq!(
        circuit.append(GateKind::H, &[1], Angle::Fixed(T::zero())),
        Err(Error::CapacityExceeded { capacity: 4 })
    );
    assert_eq!(circuit.append_unitary(1, u), Err(Error::CapacityExceeded { capacity: 4 }));
    assert_eq!(SHAPE.build::<T, 16>().map(|_| ()), Err(Error::CapacityExceeded { capacity: 16 }));
    let mut big = Circuit::<T, 64>::new(1).unwrap();
    for _ in 0..MAX_UNITARIES {
        big.append_unitary(0, u).unwrap();
    }
    assert_eq!(big.append_unitary(0, u), Err(Error::CapacityExceeded { capacity: MAX_UNITARIES }));
    let not_unitary =
        [[c(T::one(), T::zero()), c(T::one(), T::zero())], [c(T::zero(), T::zero()), c(T::one(), T::zero())]];
    assert!(Circuit::<T, 4>::new(1).unwrap().append_unitary(0, not_unitary).is_err());
    assert!(Circuit::<T, 4>::new(0).is_err());
    assert!(Circuit::<T, 4>::new(17).is_err());

    // A circuit on a register of another size, or with too few parameters.
    let mut c3 = Circuit::<T, 8>::new(3).unwrap();
    c3.append(GateKind::Rx, &[0], Angle::Param(4)).unwrap();
    assert!(matches!(c3.run(&mut psi, &[T::zero(); 5], &[]), Err(Error::LengthMismatch { .. })));
    let mut psi3 = StateVector::<T, 8>::new();
    assert!(matches!(c3.run(&mut psi3, &[T::zero(); 4], &[]), Err(Error::LengthMismatch { .. })));
    let mut record = [0u32; 0];
    let mut rng = seeded(1);
    assert!(matches!(
        c3.run_trajectory(&mut psi3, &[T::zero(); 5], &[], &NoiseModel::Noiseless, &mut rng, Some(&mut record)),
        Err(Error::LengthMismatch { .. })
    ));
}

fn amplitudes_are_checked<T: Real>() {
    let z = c(T::zero(), T::zero());
    let h = c(T::of(0.6), T::zero());
    assert_eq!(StateVector::<T, 2>::from_amplitudes([h, h]), Err(Error::NotNormalisable));
    assert_eq!(StateVector::<T, 2>::from_amplitudes([z, z]), Err(Error::NotNormalisable));
    assert_eq!(StateVector::<T, 2>::from_amplitudes([c(T::nan(), T::zero()), z]), Err(Error::NotNormalisable));
    assert_eq!(StateVector::<T, 2>::normalised([z, z]), Err(Error::NotNormalisable));
    assert!(StateVector::<T, 2>::from_amplitudes([c(T::of(0.6), T::zero()), c(T::zero(), T::of(0.8))]).is_ok());
    assert!(StateVector::<T, 4>::basis(4).is_err());
    assert!(DensityMatrix::<T, 4>::basis(4).is_err());
}

#[test]
fn bad_channel_parameters_are_errors() {
    channel_constructors_reject::<f64>();
    channel_constructors_reject::<f32>();
}

#[test]
fn bad_qubits_and_capacities_are_errors() {
    qubit_indices_are_checked::<f64>();
    qubit_indices_are_checked::<f32>();
}

#[test]
fn bad_amplitudes_are_errors() {
    amplitudes_are_checked::<f64>();
    amplitudes_are_checked::<f32>();
}

#[test]
fn bad_vqc_inputs_are_errors() {
    let mut rng = seeded(2);
    for est in [Estimator::Exact, Estimator::Trajectories { count: 3 }, Estimator::Shots { count: 3, readout: 0.0 }] {
        let mut m = vqc(NoiseModel::per_moment_depolarize(0.01).unwrap(), est);
        let mut params = vec![0.0; m.param_len()];
        m.init(&mut params, &mut rng).unwrap();
        let mut out = [0.0; 3];
        let mut grad = vec![0.0; m.param_len()];
        let mut loss = |_: &[f64], d: &mut [f64]| d.fill(1.0);
        assert_eq!(
            m.forward(&params, &[0.1; 3], &mut out, &mut rng),
            Err(Error::LengthMismatch { got: 3, expected: 4 })
        );
        assert_eq!(
            m.forward(&params, &[0.1; 5], &mut out, &mut rng),
            Err(Error::LengthMismatch { got: 5, expected: 4 })
        );
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let obs = [0.1, bad, 0.2, 0.3];
            assert_eq!(m.forward(&params, &obs, &mut out, &mut rng), Err(Error::NonFinite));
            assert_eq!(m.forward_vjp(&params, &obs, &mut out, &mut loss, &mut grad, &mut rng), Err(Error::NonFinite));
        }
        assert!(matches!(m.forward(&params[1..], &[0.1; 4], &mut out, &mut rng), Err(Error::LengthMismatch { .. })));
        assert!(matches!(m.forward(&params, &[0.1; 4], &mut out[..2], &mut rng), Err(Error::LengthMismatch { .. })));
        assert!(matches!(
            m.forward_vjp(&params, &[0.1; 4], &mut out, &mut loss, &mut grad[1..], &mut rng),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            m.forward_vjp(&params, &[0.1; 3], &mut out, &mut loss, &mut grad, &mut rng),
            Err(Error::LengthMismatch { .. })
        ));
        // Nothing was accumulated by the failed calls.
        assert!(grad.iter().all(|g| *g == 0.0));
        assert!(m.forward(&params, &[0.1; 4], &mut out, &mut rng).is_ok());
    }
    let obs = [PauliString::z(0)];
    assert!(Vqc4::new(SHAPE, &obs, NoiseModel::Noiseless, Estimator::Trajectories { count: 0 }).is_err());
    assert!(Vqc4::new(SHAPE, &obs, NoiseModel::Noiseless, Estimator::Shots { count: 10, readout: 1.5 }).is_err());
    assert!(Vqc4::new(SHAPE, &[PauliString::z(4)], NoiseModel::Noiseless, Estimator::Exact).is_err());
    assert!(Vqc4::new(SHAPE, &[], NoiseModel::Noiseless, Estimator::Exact).is_err());
    let wrong_width = Reupload { qubits: 3, ..SHAPE };
    assert!(Vqc4::new(wrong_width, &obs, NoiseModel::Noiseless, Estimator::Exact).is_err());
}

/// Any qubit list and any channel parameter: `Ok` exactly when valid, an `Err` otherwise, never a panic.
fn fuzz_apply<T: Real>(kind: usize, qubits: &[usize], p: f64) -> Result<(), TestCaseError> {
    let n = 2;
    let u = [[c(T::one(), T::zero()), c(T::zero(), T::zero())], [c(T::zero(), T::zero()), c(T::one(), T::zero())]];
    let k = KINDS[kind % KINDS.len()];
    let g = k.resolve(T::of(0.4), &u);
    let valid_q =
        qubits.len() == k.arity() && qubits.iter().all(|&q| q < n) && !(k.arity() == 2 && qubits[0] == qubits[1]);
    let mut rho = DensityMatrix::<T, 4>::new();
    prop_assert_eq!(rho.apply(&g, qubits).is_ok(), valid_q);
    let mut psi = StateVector::<T, 4>::new();
    prop_assert_eq!(psi.apply(&g, qubits).is_ok(), valid_q);
    let mut circuit = Circuit::<T, 8>::new(n).unwrap();
    if k != GateKind::U {
        prop_assert_eq!(circuit.append(k, qubits, Angle::Fixed(T::of(0.4))).is_ok(), valid_q);
    }
    let pt = T::of(p);
    let pf = pt.as_f64();
    let ch = [
        (Channel::depolarize(pt), 0.75, 1),
        (Channel::amplitude_damp(pt), 1.0, 1),
        (Channel::phase_damp(pt), 1.0, 1),
        (Channel::bit_flip(pt), 1.0, 1),
        (Channel::depolarize2(pt), 15.0 / 16.0, 2),
    ];
    for (r, max, arity) in ch {
        let in_range = (0.0..=max).contains(&pf);
        prop_assert_eq!(r.is_ok(), in_range, "p = {}", pf);
        if let Ok(ch) = r {
            let valid =
                qubits.len() == arity && qubits.iter().all(|&q| q < n) && !(arity == 2 && qubits[0] == qubits[1]);
            prop_assert_eq!(rho.apply_channel(&ch, qubits).is_ok(), valid);
        }
    }
    Ok(())
}

fn any_probability() -> impl Strategy<Value = f64> {
    prop_oneof![
        -2.0..2.0f64,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.75),
        Just(0.9375),
        Just(1.0),
        Just(-0.0),
        any::<f64>()
    ]
}

fn any_qubits() -> impl Strategy<Value = Vec<usize>> {
    proptest::collection::vec(prop_oneof![0usize..3, Just(usize::MAX), any::<usize>()], 0..4)
}

proptest! {
    #![proptest_config(Config { cases: 512, failure_persistence: None, ..Config::default() })]

    #[test]
    fn any_input_is_ok_or_err_never_a_panic(kind in 0usize..12, qubits in any_qubits(), p in any_probability()) {
        fuzz_apply::<f64>(kind, &qubits, p)?;
        fuzz_apply::<f32>(kind, &qubits, p)?;
    }
}
