//! Random gates and channels on a density matrix of 1–4 qubits, then the same gates as a circuit under a noise
//! model (`PerMoment`, validated `per_gate`, or `Hardware`, hand-built or scaled) with `Circuit::run_density`.
//!
//! Channel parameters are arbitrary f64s: the validating constructors must return `Err` exactly for values
//! outside their documented ranges (NaN included), and a hand-built invalid channel or noise model must be
//! rejected by `apply_channel` / `run_density` without touching the state. Asserted after every step:
//! Tr ρ = 1, ρ = ρ†, diagonal in [−1e-9, 1 + 1e-9], |ρ_ij|² ≤ ρ_ii ρ_jj. The noisy run must also equal a manual
//! replay of its moments with `apply` and `apply_channel`.
#![no_main]

use arbitrary::{Arbitrary, Result, Unstructured};
use decohere_core::{Angle, Channel, Circuit, DensityMatrix, Gate, GateKind, HardwareNoise, NoiseModel, QuantumState};
use decohere_fuzz::*;
use libfuzzer_sys::fuzz_target;

const CAP: usize = 40;
const MAX_OPS: usize = 64;

/// A channel as asked for: its constructor and parameters.
#[derive(Debug, Clone, Copy)]
enum ChannelSpec {
    Depolarize(f64),
    AmplitudeDamp(f64),
    PhaseDamp(f64),
    BitFlip(f64),
    Pauli(f64, f64, f64),
    Depolarize2(f64),
}

fn in_range(v: f64, max: f64) -> bool {
    v >= 0.0 && v <= max
}

impl ChannelSpec {
    fn arbitrary(u: &mut Unstructured) -> Result<Self> {
        Ok(match u.choose_index(6)? {
            0 => ChannelSpec::Depolarize(probability(u)?),
            1 => ChannelSpec::AmplitudeDamp(probability(u)?),
            2 => ChannelSpec::PhaseDamp(probability(u)?),
            3 => ChannelSpec::BitFlip(probability(u)?),
            4 => {
                // Scaled down so that px + py + pz ≤ 1 is often true.
                let s = [1.0, 0.5, 1.0 / 3.0][u.choose_index(3)?];
                ChannelSpec::Pauli(probability(u)? * s, probability(u)? * s, probability(u)? * s)
            }
            _ => ChannelSpec::Depolarize2(probability(u)?),
        })
    }

    /// The documented ranges (NaN outside all of them).
    fn valid(self) -> bool {
        match self {
            ChannelSpec::Depolarize(p) => in_range(p, 0.75),
            ChannelSpec::AmplitudeDamp(g) | ChannelSpec::PhaseDamp(g) => in_range(g, 1.0),
            ChannelSpec::BitFlip(p) => in_range(p, 1.0),
            ChannelSpec::Pauli(x, y, z) => {
                in_range(x, 1.0) && in_range(y, 1.0) && in_range(z, 1.0) && in_range(x + y + z, 1.0)
            }
            ChannelSpec::Depolarize2(p) => in_range(p, 15.0 / 16.0),
        }
    }

    fn arity(self) -> usize {
        if matches!(self, ChannelSpec::Depolarize2(_)) {
            2
        } else {
            1
        }
    }

    /// Through the validating constructor.
    fn build(self) -> decohere_core::Result<Channel<f64>> {
        match self {
            ChannelSpec::Depolarize(p) => Channel::depolarize(p),
            ChannelSpec::AmplitudeDamp(g) => Channel::amplitude_damp(g),
            ChannelSpec::PhaseDamp(g) => Channel::phase_damp(g),
            ChannelSpec::BitFlip(p) => Channel::bit_flip(p),
            ChannelSpec::Pauli(x, y, z) => Channel::pauli(x, y, z),
            ChannelSpec::Depolarize2(p) => Channel::depolarize2(p),
        }
    }

    /// The public variant, unvalidated.
    fn raw(self) -> Channel<f64> {
        match self {
            ChannelSpec::Depolarize(p) => Channel::Depolarize { p },
            ChannelSpec::AmplitudeDamp(gamma) => Channel::AmplitudeDamp { gamma },
            ChannelSpec::PhaseDamp(gamma) => Channel::PhaseDamp { gamma },
            ChannelSpec::BitFlip(p) => Channel::BitFlip { p },
            ChannelSpec::Pauli(px, py, pz) => Channel::Pauli { px, py, pz },
            ChannelSpec::Depolarize2(p) => Channel::Depolarize2 { p },
        }
    }
}

#[derive(Debug, Clone)]
enum Op {
    /// `apply` on the state and `Circuit::append` (fixed, finite angle).
    Gate { kind: GateKind, qubits: Vec<usize>, angle: f64 },
    /// e^{iα}RZ(β)RY(γ)RZ(δ): `apply(Gate::Single)` and `append_unitary`.
    Unitary { qubit: usize, angles: [f64; 4] },
    /// `DensityMatrix::apply_channel`, on the state only.
    Channel { channel: ChannelSpec, qubits: Vec<usize> },
    /// `Circuit::new_moment`.
    NewMoment,
}

#[derive(Debug, Clone, Copy)]
enum NoiseSpec {
    /// `NoiseModel::PerMoment(channel)`, built by hand (run_density validates it).
    PerMoment(ChannelSpec),
    /// `NoiseModel::per_moment_depolarize(p)`.
    PerMomentDepolarize(f64),
    /// `NoiseModel::per_gate(single, pair)`.
    PerGate { single: ChannelSpec, pair: Option<ChannelSpec> },
    /// `NoiseModel::Hardware(..)`, built by hand (run_density validates it).
    Hardware { single: ChannelSpec, pair: ChannelSpec, idle: ChannelSpec, readout: ChannelSpec },
    /// `NoiseModel::hardware(scale)`.
    HardwareScaled(f64),
}

impl NoiseSpec {
    fn valid(self) -> bool {
        match self {
            NoiseSpec::PerMoment(c) => c.valid() && c.arity() == 1,
            NoiseSpec::PerMomentDepolarize(p) => in_range(p, 0.75),
            NoiseSpec::PerGate { single, pair } => {
                single.valid() && single.arity() == 1 && pair.is_none_or(|p| p.valid() && p.arity() == 2)
            }
            NoiseSpec::Hardware { single, pair, idle, readout } => {
                [single, idle, readout].iter().all(|c| c.valid() && c.arity() == 1) && pair.valid() && pair.arity() == 2
            }
            NoiseSpec::HardwareScaled(s) => in_range(s, HardwareNoise::<f64>::MAX_SCALE),
        }
    }

    /// Through the validating constructor where there is one.
    fn build(self) -> decohere_core::Result<NoiseModel<f64>> {
        match self {
            NoiseSpec::PerMoment(c) => Ok(NoiseModel::PerMoment(c.raw())),
            NoiseSpec::PerMomentDepolarize(p) => NoiseModel::per_moment_depolarize(p),
            NoiseSpec::PerGate { single, pair } => NoiseModel::per_gate(single.raw(), pair.map(ChannelSpec::raw)),
            NoiseSpec::Hardware { .. } => Ok(self.raw()),
            NoiseSpec::HardwareScaled(s) => NoiseModel::hardware(s),
        }
    }

    fn raw(self) -> NoiseModel<f64> {
        match self {
            NoiseSpec::PerMoment(c) => NoiseModel::PerMoment(c.raw()),
            NoiseSpec::PerMomentDepolarize(p) => NoiseModel::PerMoment(Channel::Depolarize { p }),
            NoiseSpec::PerGate { single, pair } => {
                NoiseModel::PerGate { single: single.raw(), pair: pair.map(ChannelSpec::raw) }
            }
            NoiseSpec::Hardware { single, pair, idle, readout } => NoiseModel::Hardware(HardwareNoise {
                single: single.raw(),
                pair: pair.raw(),
                idle: idle.raw(),
                readout: readout.raw(),
            }),
            // An out-of-range scale has no model: the defaults' channels at that scale, unvalidated.
            NoiseSpec::HardwareScaled(s) => NoiseModel::Hardware(HardwareNoise {
                single: Channel::Depolarize { p: s * HardwareNoise::<f64>::SINGLE_DEPOLARIZE },
                pair: Channel::Depolarize2 { p: s * HardwareNoise::<f64>::PAIR_DEPOLARIZE },
                idle: Channel::AmplitudeDamp { gamma: s * HardwareNoise::<f64>::IDLE_AMPLITUDE_DAMP },
                readout: Channel::BitFlip { p: s * HardwareNoise::<f64>::READOUT_BIT_FLIP },
            }),
        }
    }
}

#[derive(Debug)]
struct Program {
    dim: usize,
    noise: NoiseSpec,
    ops: Vec<Op>,
}

impl<'a> Arbitrary<'a> for Program {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Self> {
        let dim = dim_of(u.arbitrary()?);
        let noise = match u.choose_index(5)? {
            0 => NoiseSpec::PerMoment(ChannelSpec::arbitrary(u)?),
            1 => NoiseSpec::PerMomentDepolarize(probability(u)?),
            2 => NoiseSpec::Hardware {
                single: ChannelSpec::arbitrary(u)?,
                pair: ChannelSpec::arbitrary(u)?,
                idle: ChannelSpec::arbitrary(u)?,
                readout: ChannelSpec::arbitrary(u)?,
            },
            3 => NoiseSpec::HardwareScaled(probability(u)? * 100.0),
            _ => {
                let single = ChannelSpec::arbitrary(u)?;
                let pair = if u.arbitrary()? { Some(ChannelSpec::arbitrary(u)?) } else { None };
                NoiseSpec::PerGate { single, pair }
            }
        };
        let mut ops = Vec::new();
        while !u.is_empty() && ops.len() < MAX_OPS {
            let tag: u8 = u.arbitrary()?;
            let op = match tag {
                0..=119 => {
                    let kind = KINDS[tag as usize % KINDS.len()];
                    if kind == GateKind::U {
                        Op::Unitary { qubit: qubit(u)?, angles: [angle(u)?, angle(u)?, angle(u)?, angle(u)?] }
                    } else {
                        Op::Gate { kind, qubits: qubit_list(u, kind.arity())?, angle: finite_angle(u)? }
                    }
                }
                120..=239 => {
                    let channel = ChannelSpec::arbitrary(u)?;
                    Op::Channel { channel, qubits: qubit_list(u, channel.arity())? }
                }
                _ => Op::NewMoment,
            };
            ops.push(op);
        }
        Ok(Program { dim, noise, ops })
    }
}

/// Replays `circ` under `noise` gate by gate and channel by channel through the checked public API.
fn replay<const D: usize, const C: usize>(
    circ: &Circuit<f64, C>,
    rho: &mut DensityMatrix<f64, D>,
    noise: &NoiseModel<f64>,
) {
    let n = circ.qubits();
    for range in circ.moment_ranges() {
        for op in &circ.ops()[range.clone()] {
            let g = circ.gate_of(op, &[], &[]);
            let q = op.qubit_pair();
            rho.apply(&g, &q[..op.kind.arity()]).expect("circuit ops have valid qubits");
        }
        match noise {
            NoiseModel::Noiseless => {}
            NoiseModel::PerMoment(ch) => {
                for q in 0..n {
                    rho.apply_channel(ch, &[q]).expect("valid per-moment channel");
                }
            }
            NoiseModel::PerGate { single, pair } => {
                for op in &circ.ops()[range] {
                    let [a, b] = op.qubit_pair();
                    if op.kind.arity() == 1 {
                        rho.apply_channel(single, &[a]).expect("valid single channel");
                    } else if let Some(p) = pair {
                        rho.apply_channel(p, &[a, b]).expect("valid pair channel");
                    } else {
                        rho.apply_channel(single, &[a]).expect("valid single channel");
                        rho.apply_channel(single, &[b]).expect("valid single channel");
                    }
                }
            }
            NoiseModel::Hardware(h) => {
                let last = range.end == circ.ops().len();
                for op in &circ.ops()[range] {
                    let [a, b] = op.qubit_pair();
                    if op.kind.arity() == 1 {
                        rho.apply_channel(&h.single, &[a]).expect("valid single channel");
                    } else {
                        rho.apply_channel(&h.pair, &[a, b]).expect("valid pair channel");
                    }
                }
                for q in 0..n {
                    rho.apply_channel(&h.idle, &[q]).expect("valid idle channel");
                }
                if last {
                    for q in 0..n {
                        rho.apply_channel(&h.readout, &[q]).expect("valid readout channel");
                    }
                }
            }
        }
    }
}

fn run<const D: usize>(prog: &Program) {
    let n = DensityMatrix::<f64, D>::QUBITS;
    let mut dm = DensityMatrix::<f64, D>::new();
    let mut circ = Circuit::<f64, CAP>::new(n).expect("1–4 qubits");
    let mut ops_in_circuit = 0usize;

    for (step, op) in prog.ops.iter().enumerate() {
        let ctx = (step, op);
        match op {
            Op::Gate { kind, qubits, angle } => {
                let q_ok = qubits_valid(qubits, kind.arity(), n);
                let g = kind.resolve(*angle, &[[Default::default(); 2]; 2]);
                let r = dm.apply(&g, qubits);
                assert_eq!(r.is_ok(), q_ok, "apply returned {r:?} at {ctx:?}");
                let r = circ.append(*kind, qubits, Angle::Fixed(*angle));
                assert_eq!(r.is_ok(), q_ok && ops_in_circuit < CAP, "append returned {r:?} at {ctx:?}");
                ops_in_circuit += r.is_ok() as usize;
            }
            Op::Unitary { qubit, angles } => {
                let [a, b, c, d] = *angles;
                let u = unitary_from_angles(a, b, c, d);
                // Finite for every finite angle; non-finite angles give NaN entries.
                let finite = mat2_finite(&u);
                assert_eq!(finite, angles.iter().all(|x| x.is_finite()), "harness: U from {angles:?} = {u:?}");
                let q_ok = *qubit < n;
                if finite {
                    let r = dm.apply(&Gate::Single(u), &[*qubit]);
                    assert_eq!(r.is_ok(), q_ok, "apply(U) returned {r:?} at {ctx:?}");
                    let held = circ.ops().iter().filter(|o| o.kind == GateKind::U).count();
                    let r = circ.append_unitary(*qubit, u);
                    let expect = q_ok && ops_in_circuit < CAP && held < decohere_core::sim::circuit::MAX_UNITARIES;
                    assert_eq!(
                        r.is_ok(),
                        expect,
                        "append_unitary returned {r:?} with {held} U and {ops_in_circuit} ops held at {ctx:?}"
                    );
                    ops_in_circuit += r.is_ok() as usize;
                } else {
                    let r = circ.append_unitary(*qubit, u);
                    assert!(r.is_err(), "append_unitary accepted a non-finite matrix at {ctx:?}");
                }
            }
            Op::Channel { channel, qubits } => {
                let built = channel.build();
                assert_eq!(built.is_ok(), channel.valid(), "constructor returned {built:?} at {ctx:?}");
                match built {
                    Ok(ch) => {
                        assert_eq!(ch, channel.raw(), "constructor changed the parameters at {ctx:?}");
                        assert!(ch.validate().is_ok(), "validate rejected a constructed channel at {ctx:?}");
                        let q_ok = qubits_valid(qubits, channel.arity(), n);
                        let before = dm.clone();
                        let r = dm.apply_channel(&ch, qubits);
                        assert_eq!(r.is_ok(), q_ok, "apply_channel returned {r:?} at {ctx:?}");
                        if r.is_err() {
                            assert_eq!(dm, before, "a failed apply_channel changed the state at {ctx:?}");
                        }
                    }
                    Err(_) => {
                        let raw = channel.raw();
                        assert!(raw.validate().is_err(), "validate accepted {raw:?} at {ctx:?}");
                        let before = dm.clone();
                        let r = dm.apply_channel(&raw, qubits);
                        assert!(r.is_err(), "apply_channel accepted the invalid {raw:?} at {ctx:?}");
                        assert_eq!(dm, before, "a failed apply_channel changed the state at {ctx:?}");
                    }
                }
            }
            Op::NewMoment => circ.new_moment(),
        }
        check_density(&dm, &ctx);
    }

    // The gates again, as a circuit under the noise model: from |0…0⟩ and from the mixed state above.
    let built = prog.noise.build();
    let valid = prog.noise.valid();
    match &prog.noise {
        // PerMoment and Hardware are built by hand, so only run_density can reject them.
        NoiseSpec::PerMoment(_) | NoiseSpec::Hardware { .. } => assert!(built.is_ok()),
        _ => assert_eq!(built.is_ok(), valid, "noise model constructor returned {built:?}"),
    }
    let model = built.unwrap_or_else(|_| prog.noise.raw());
    assert_eq!(model.validate().is_ok(), valid, "NoiseModel::validate disagrees for {model:?}");
    for start in [DensityMatrix::<f64, D>::new(), dm.clone()] {
        let mut a = start.clone();
        let r = circ.run_density(&mut a, &[], &[], &model);
        assert_eq!(r.is_ok(), valid, "run_density returned {r:?} under {model:?}");
        if !valid {
            assert_eq!(a, start, "a failed run_density changed the state");
            continue;
        }
        check_density(&a, &("run_density", &model));
        let mut b = start.clone();
        replay(&circ, &mut b, &model);
        let d = density_distance(&a, &b);
        assert!(!bad(d, TOL), "run_density under {model:?} differs from a manual replay by {d}");
    }
}

fuzz_target!(|prog: Program| {
    dispatch_dim!(prog.dim, run, &prog);
});
