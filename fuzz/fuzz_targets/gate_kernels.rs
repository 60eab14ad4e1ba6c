//! Random gate sequences on a statevector and a density matrix of 1–4 qubits, applied directly through the
//! checked `QuantumState::apply` and through a `Circuit` (append / append_unitary, then run). Raw qubit indices
//! come from the input, so out-of-range, repeated and wrong-count qubit lists must be `Err`, never a panic.
//!
//! Asserted: ‖ψ‖ = 1, Tr ρ = 1, ρ = ρ†, ρ = |ψ⟩⟨ψ|, equal expectations and probabilities (all within 1e-9),
//! the circuit reproduces the direct application, and every `Ok`/`Err` is the documented one.
#![no_main]

use arbitrary::{Arbitrary, Result, Unstructured};
use decohere_core::sim::complex::Mat2;
use decohere_core::{Angle, Circuit, DensityMatrix, Gate, GateKind, PauliString, QuantumState, StateVector};
use decohere_fuzz::*;
use libfuzzer_sys::fuzz_target;

/// Circuit capacity: small enough that long inputs also exercise `CapacityExceeded`.
const CAP: usize = 48;
const MAX_OPS: usize = 72;
const N_PARAMS: usize = 4;
const N_INPUTS: usize = 3;

#[derive(Debug, Clone, Copy)]
enum AngleSpec {
    Fixed(f64),
    Param(u16),
    Encoded { input: u16, scale: u16, encoding: decohere_core::Encoding },
}

impl AngleSpec {
    fn to_core(self) -> Angle<f64> {
        match self {
            AngleSpec::Fixed(a) => Angle::Fixed(a),
            AngleSpec::Param(i) => Angle::Param(i),
            AngleSpec::Encoded { input, scale, encoding } => Angle::Encoded { input, scale, encoding },
        }
    }
    /// Indices in range of the program's vectors.
    fn indices_ok(self) -> bool {
        match self {
            AngleSpec::Fixed(_) => true,
            AngleSpec::Param(i) => (i as usize) < N_PARAMS,
            AngleSpec::Encoded { input, scale, .. } => (input as usize) < N_INPUTS && (scale as usize) < N_PARAMS,
        }
    }
    /// The numeric angle, if its indices are in range.
    fn value(self, params: &[f64], inputs: &[f64]) -> Option<f64> {
        match self {
            AngleSpec::Fixed(a) => Some(a),
            AngleSpec::Param(i) => params.get(i as usize).copied(),
            AngleSpec::Encoded { input, scale, encoding } => {
                Some(encoding.apply(*params.get(scale as usize)? * *inputs.get(input as usize)?))
            }
        }
    }
}

#[derive(Debug, Clone)]
enum Op {
    /// A gate of `kind` on `qubits`: `apply` on both states, `Circuit::append`.
    Gate { kind: GateKind, qubits: Vec<usize>, angle: AngleSpec },
    /// A general unitary e^{iα}RZ(β)RY(γ)RZ(δ): `apply(Gate::Single)` on both states, `append_unitary`.
    Unitary { qubits: Vec<usize>, angles: [f64; 4] },
    /// Any 2×2 matrix offered to `append_unitary` of a scratch circuit: accepted only when unitary.
    RawMatrix { qubit: usize, m: [[(f64, f64); 2]; 2] },
    /// `Circuit::new_moment`.
    NewMoment,
}

#[derive(Debug)]
struct Program {
    dim: usize,
    params: [f64; N_PARAMS],
    inputs: [f64; N_INPUTS],
    ops: Vec<Op>,
    observables: Vec<PauliString>,
}

fn index(u: &mut Unstructured, len: usize) -> Result<u16> {
    let b: u8 = u.arbitrary()?;
    Ok(if b < 0xf8 { (b as usize % (len + 1)) as u16 } else { u.arbitrary()? })
}

/// A parameter or input: any f64, NaN, ±∞ and overflowing λ·s included, since `Circuit::run` must reject a
/// non-finite angle as `append` does. With the `finite-params` feature, finite and below 1e150 (so λ·s stays
/// finite): that skips the check while the core lets such angles through.
fn value(u: &mut Unstructured) -> Result<f64> {
    if cfg!(feature = "finite-params") {
        Ok(finite_angle(u)?.clamp(-1e150, 1e150))
    } else {
        angle(u)
    }
}

impl<'a> Arbitrary<'a> for Program {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let dim = dim_of(u.arbitrary()?);
        let mut params = [0.0; N_PARAMS];
        for p in &mut params {
            *p = value(u)?;
        }
        let mut inputs = [0.0; N_INPUTS];
        for x in &mut inputs {
            *x = value(u)?;
        }
        let n_obs = u.choose_index(4)?;
        let observables = (0..n_obs).map(|_| pauli(u)).collect::<Result<_>>()?;
        let mut ops = Vec::new();
        while !u.is_empty() && ops.len() < MAX_OPS {
            let tag: u8 = u.arbitrary()?;
            let op = match tag {
                0..=199 => {
                    let kind = KINDS[tag as usize % KINDS.len()];
                    let qubits = qubit_list(u, kind.arity())?;
                    let a: u8 = u.arbitrary()?;
                    let angle = match a {
                        0..=219 => AngleSpec::Fixed(angle(u)?),
                        220..=239 => AngleSpec::Param(index(u, N_PARAMS)?),
                        _ => AngleSpec::Encoded {
                            input: index(u, N_INPUTS)?,
                            scale: index(u, N_PARAMS)?,
                            encoding: encoding(u)?,
                        },
                    };
                    Op::Gate { kind, qubits, angle }
                }
                200..=229 => {
                    let qubits = qubit_list(u, 1)?;
                    let angles = [angle(u)?, angle(u)?, angle(u)?, angle(u)?];
                    Op::Unitary { qubits, angles }
                }
                230..=244 => {
                    let qubit = qubit(u)?;
                    let base = unitary_from_angles(angle(u)?, angle(u)?, angle(u)?, angle(u)?);
                    let mut m = [[(0.0, 0.0); 2]; 2];
                    for i in 0..2 {
                        for j in 0..2 {
                            // Perturb a unitary by a chosen amount, or take raw values.
                            let mode: u8 = u.arbitrary()?;
                            let e = match mode % 4 {
                                0 => (base[i][j].re, base[i][j].im),
                                1 => (base[i][j].re + probability(u)? * 1e-8, base[i][j].im),
                                2 => (base[i][j].re * (1.0 + probability(u)? * 1e-9), base[i][j].im),
                                _ => (angle(u)?, angle(u)?),
                            };
                            m[i][j] = e;
                        }
                    }
                    Op::RawMatrix { qubit, m }
                }
                _ => Op::NewMoment,
            };
            ops.push(op);
        }
        Ok(Program { dim, params, inputs, ops, observables })
    }
}

fn check_pair<const D: usize>(sv: &StateVector<f64, D>, dm: &DensityMatrix<f64, D>, ctx: &dyn core::fmt::Debug) {
    check_statevector(sv, ctx);
    check_density(dm, ctx);
    let pure = DensityMatrix::from_statevector(sv);
    let d = density_distance(dm, &pure);
    assert!(!bad(d, TOL), "density matrix differs from |ψ⟩⟨ψ| by {d} after {ctx:?}");
}

fn run<const D: usize>(prog: &Program) {
    let n = StateVector::<f64, D>::QUBITS;
    let (params, inputs) = (&prog.params[..], &prog.inputs[..]);
    let mut sv = StateVector::<f64, D>::new();
    let mut dm = DensityMatrix::<f64, D>::new();
    let mut circ = Circuit::<f64, CAP>::new(n).expect("1–4 qubits");
    let mut ops_in_circuit = 0usize;
    let mut unitaries_in_circuit = 0usize;
    // Whether the circuit holds exactly the gates applied directly (its indices all in range).
    let mut circuit_runs = true;
    // Whether some appended gate's angle resolves to NaN or ±∞ (from params, inputs or an overflowing λ·s).
    let mut circuit_nonfinite = false;
    // Whether every gate applied directly is also in the circuit (appends fail once CAP or MAX_UNITARIES is hit).
    let mut circuit_complete = true;

    for (step, op) in prog.ops.iter().enumerate() {
        let ctx = (step, op);
        match op {
            Op::Gate { kind, qubits, angle } => {
                let kind = *kind;
                let q_ok = qubits_valid(qubits, kind.arity(), n);
                let value = angle.value(params, inputs);
                let direct = kind != GateKind::U && value.is_some_and(f64::is_finite);
                if direct {
                    let g = kind.resolve(value.unwrap(), &[[Default::default(); 2]; 2]);
                    let r1 = sv.apply(&g, qubits);
                    let r2 = dm.apply(&g, qubits);
                    assert_eq!(r1.is_ok(), q_ok, "statevector apply returned {r1:?} at {ctx:?}");
                    assert_eq!(r2.is_ok(), q_ok, "density apply returned {r2:?} at {ctx:?}");
                }
                let applied = direct && q_ok;
                let r = circ.append(kind, qubits, angle.to_core());
                circuit_complete &= r.is_ok() || !applied;
                let finite = !matches!(angle, AngleSpec::Fixed(a) if !a.is_finite());
                let expect = kind != GateKind::U && q_ok && finite && ops_in_circuit < CAP;
                assert_eq!(r.is_ok(), expect, "Circuit::append returned {r:?} at {ctx:?}");
                if r.is_ok() {
                    ops_in_circuit += 1;
                    if !angle.indices_ok() {
                        circuit_runs = false;
                    } else {
                        // An appended gate was applied directly too: its value is in range and finite.
                        // In range, so only a non-finite value kept it from being applied directly.
                        circuit_nonfinite |= !direct;
                    }
                }
            }
            Op::Unitary { qubits, angles } => {
                let [a, b, c, d] = *angles;
                let u = unitary_from_angles(a, b, c, d);
                // Finite for every finite angle; non-finite angles give NaN entries.
                let finite = mat2_finite(&u);
                assert_eq!(finite, angles.iter().all(|x| x.is_finite()), "harness: U from {angles:?} = {u:?}");
                let q_ok = qubits_valid(qubits, 1, n);
                if finite {
                    let g = Gate::Single(u);
                    let r1 = sv.apply(&g, qubits);
                    let r2 = dm.apply(&g, qubits);
                    assert_eq!(r1.is_ok(), q_ok, "statevector apply(U) returned {r1:?} at {ctx:?}");
                    assert_eq!(r2.is_ok(), q_ok, "density apply(U) returned {r2:?} at {ctx:?}");
                }
                let applied = finite && q_ok;
                if qubits.len() == 1 {
                    let r = circ.append_unitary(qubits[0], u);
                    circuit_complete &= r.is_ok() || !applied;
                    let room =
                        unitaries_in_circuit < decohere_core::sim::circuit::MAX_UNITARIES && ops_in_circuit < CAP;
                    let expect = finite && q_ok && room;
                    assert_eq!(r.is_ok(), expect, "append_unitary returned {r:?} at {ctx:?}");
                    if r.is_ok() {
                        ops_in_circuit += 1;
                        unitaries_in_circuit += 1;
                    }
                }
            }
            Op::RawMatrix { qubit, m } => {
                let mat: Mat2<f64> = m.map(|row| row.map(|(re, im)| decohere_core::sim::complex::c(re, im)));
                let mut scratch = Circuit::<f64, 2>::new(n).expect("1–4 qubits");
                let r = scratch.append_unitary(*qubit, mat);
                let defect = unitarity_defect(&mat);
                let q_ok = *qubit < n;
                if r.is_ok() {
                    assert!(q_ok, "append_unitary accepted qubit {qubit} of {n} at {ctx:?}");
                    assert!(
                        defect <= 2.0 * TOL,
                        "append_unitary accepted a non-unitary matrix (defect {defect}) at {ctx:?}"
                    );
                } else if q_ok && defect < 0.5 * TOL {
                    panic!("append_unitary rejected a unitary matrix (defect {defect}): {r:?} at {ctx:?}");
                }
            }
            Op::NewMoment => circ.new_moment(),
        }
        check_pair(&sv, &dm, &ctx);
    }

    // A run also refuses any non-finite value in the parameter or input range the circuit reads, even one no
    // angle turns into NaN (tanh(±∞) is finite): a non-finite observation is an error, not an input.
    let finite = |v: &[f64], n: usize| v.len() < n || v[..n].iter().all(|x| x.is_finite());
    circuit_nonfinite |= !finite(params, circ.param_len()) || !finite(inputs, circ.input_len());

    // The circuit replays the same gates (reordered only across disjoint qubits).
    let mut sv2 = StateVector::<f64, D>::new();
    let mut dm2 = DensityMatrix::<f64, D>::new();
    let r1 = circ.run(&mut sv2, params, inputs);
    let r2 = circ.run(&mut dm2, params, inputs);
    assert!(r1.is_ok() || !circuit_runs || circuit_nonfinite, "Circuit::run(statevector) returned {r1:?}");
    assert!(r2.is_ok() || !circuit_runs || circuit_nonfinite, "Circuit::run(density) returned {r2:?}");
    assert!(r1.is_err() || circuit_runs, "Circuit::run(statevector) accepted out-of-range indices");
    assert!(r2.is_err() || circuit_runs, "Circuit::run(density) accepted out-of-range indices");
    if circuit_runs && circuit_nonfinite {
        assert!(
            r1.is_err() && r2.is_err(),
            "Circuit::run accepted a gate whose angle is not finite (params {params:?}, inputs {inputs:?}): \
             {r1:?} / {r2:?}, amplitudes {:?}",
            sv2.amplitudes()
        );
    }
    if r1.is_ok() && r2.is_ok() {
        check_pair(&sv2, &dm2, &"Circuit::run");
        let mut dm3 = DensityMatrix::<f64, D>::new();
        circ.run_density(&mut dm3, params, inputs, &decohere_core::NoiseModel::Noiseless).expect("noiseless run");
        let d = density_distance(&dm2, &dm3);
        assert!(!bad(d, TOL), "run_density(Noiseless) differs from run by {d}");
    }
    if r1.is_ok() && circuit_complete {
        let overlap = sv.inner(&sv2);
        assert!(
            !bad(cdist(overlap, decohere_core::sim::complex::c(1.0, 0.0)), TOL),
            "circuit run differs from direct application: ⟨ψ_direct|ψ_circuit⟩ = {overlap}"
        );
        let d = density_distance(&dm, &dm2);
        assert!(!bad(d, TOL), "circuit run (density) differs from direct application by {d}");
    }
    // A register of the wrong size is an Err.
    if n != 1 {
        let mut small = StateVector::<f64, 2>::new();
        assert!(circ.run(&mut small, params, inputs).is_err(), "Circuit::run accepted a 1-qubit state for {n}");
    }

    // Expectations and probabilities agree between the representations.
    for p in &prog.observables {
        let e1 = sv.expectation(p);
        let e2 = dm.expectation(p);
        let fits = p.min_qubits() <= n;
        assert_eq!(e1.is_ok(), fits, "statevector expectation of {p} returned {e1:?}");
        assert_eq!(e2.is_ok(), fits, "density expectation of {p} returned {e2:?}");
        if let (Ok(a), Ok(b)) = (e1, e2) {
            assert!(!bad((a - b).abs(), TOL), "⟨{p}⟩ = {a} (statevector) vs {b} (density)");
            assert!(!bad(a.abs() - 1.0, TOL), "|⟨{p}⟩| = {a} > 1");
        }
    }
    let mut p1 = [0.0; D];
    let mut p2 = [0.0; D];
    sv.probabilities(&mut p1).expect("length D");
    dm.probabilities(&mut p2).expect("length D");
    assert!(sv.probabilities(&mut [0.0; 1][..]).is_err(), "probabilities accepted a slice of length 1");
    assert!(!bad((p1.iter().sum::<f64>() - 1.0).abs(), TOL), "probabilities {p1:?} do not sum to 1");
    for i in 0..D {
        assert!(!bad((p1[i] - p2[i]).abs(), TOL), "P({i}) = {} (statevector) vs {} (density)", p1[i], p2[i]);
    }
    for q in 0..n {
        let bit = 1usize << (n - 1 - q);
        let expect: f64 = (0..D).filter(|j| j & bit != 0).map(|j| p1[j]).sum();
        let a = sv.probability_one_raw(q);
        let b = dm.probability_one_raw(q);
        assert!(!bad((a - expect).abs(), TOL) && !bad((b - expect).abs(), TOL), "P(q{q} = 1): {a} / {b} vs {expect}");
    }
}

fuzz_target!(|prog: Program| {
    dispatch_dim!(prog.dim, run, &prog);
});
