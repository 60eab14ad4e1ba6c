"""The workload every peer is timed on, defined once.

The 4-qubit, 5-layer data re-uploading circuit of TensorFlow Quantum's RL
tutorial ("Parametrized Quantum Circuits for Reinforcement Learning"), with the
moment structure Cirq gives it when the tutorial's `generate_circuit` builds it:

    per layer l = 0..4:
        [RX(theta[l,q,0]) on every q]
        [RY(theta[l,q,1]) on every q]
        [RZ(theta[l,q,2]) on every q]
        [CZ(0,1)] [CZ(1,2)] [CZ(2,3)] [CZ(0,3)]        (four separate moments)
        [RX(x[l,q]) on every q],  x[l,q] = tanh(lambda[l,q] * s[q])
    finally:
        [RX(theta[5,q,0])] [RY(theta[5,q,1])] [RZ(theta[5,q,2])]

8 moments per layer, 5 * 8 + 3 = 43 moments; 72 weights theta and 20
input scalings lambda (92 trainable parameters), 92 rotation angles ("symbols").
RX(a) = exp(-i a X / 2), likewise RY, RZ (Cirq's, Qiskit's, PennyLane's and
TensorCircuit's convention; Qulacs' parametric rotations are exp(+i a X / 2), so
bench_peers.py feeds it -a). Qubit q is `cirq.LineQubit(q)`, Qiskit qubit q, PennyLane wire q.

Noise: Cirq's `circuit.with_noise(cirq.depolarize(p))`, p = 0.003: after every
moment, the channel rho -> (1-p) rho + p/3 (X rho X + Y rho Y + Z rho Z) on every
qubit, idle ones included (43 * 4 = 172 channels).  Qiskit's
`depolarizing_error(lam, 1)` is rho -> (1-lam) rho + lam I/2, the same channel for
lam = 4p/3; PennyLane's `DepolarizingChannel(p)` uses Cirq's p.

Observables: Z0 Z1 and Z2 Z3 (the tutorial's two Q-values for CartPole).

Parameters are fixed and deterministic: theta ~ U(0, pi) (the tutorial's
initialiser), lambda = 1 (likewise), from `numpy.random.default_rng(SEED)`; a
batch of 16 inputs s ~ U(-1, 1)^4, and for the DQN update 16 next states,
actions, rewards and terminal flags from the same generator.

This module needs only numpy; the Cirq helpers import Cirq when called, so the
TensorFlow Quantum venv (which pins its own Cirq) can use them too.
"""

from dataclasses import dataclass

import numpy as np

N_QUBITS = 4
N_LAYERS = 5
P_NOISE = 0.003
BATCH = 16
GAMMA = 0.99
SEED = 20250703

N_THETA = 3 * N_QUBITS * (N_LAYERS + 1)  # 72
N_LAMBDA = N_QUBITS * N_LAYERS  # 20
N_SYMBOLS = N_THETA + N_LAMBDA  # 92 rotation angles
N_MOMENTS = 8 * N_LAYERS + 3  # 43

# Z-strings measured: Q-value of action a is <Z_{OBSERVABLES[a][0]} Z_{OBSERVABLES[a][1]}>.
OBSERVABLES = ((0, 1), (2, 3))
OBSERVABLE_NAMES = ("Z0Z1", "Z2Z3")

AXES = ("rx", "ry", "rz")


def theta_index(layer, qubit, axis, n_qubits=N_QUBITS):
    """Index into theta (and into the symbol vector) of a trainable rotation."""
    return (layer * n_qubits + qubit) * 3 + axis


def input_index(layer, qubit, n_qubits=N_QUBITS, n_layers=N_LAYERS):
    """Index into the symbol vector of the encoding rotation x[layer, qubit]."""
    return 3 * n_qubits * (n_layers + 1) + layer * n_qubits + qubit


def ring(n_qubits):
    """The CZ ring of n qubits as decohere's `Reupload::build` and Cirq's EARLIEST insertion place it:
    CZ(0,1), CZ(1,2), ..., CZ(n-2,n-1), then CZ(0,n-1) (for n > 2), each in a moment of its own
    (every one shares a qubit with the one before)."""
    pairs = [(q, q + 1) for q in range(n_qubits - 1)]
    return pairs + [(0, n_qubits - 1)] if n_qubits > 2 else pairs


def moments(n_qubits=N_QUBITS, n_layers=N_LAYERS):
    """The circuit as a framework-neutral list of moments.

    Each moment is a list of `(gate, qubits, symbol)`: gate in rx/ry/rz/cz,
    qubits a tuple, symbol the index of the rotation's angle in the vector
    returned by `symbol_values` (None for cz). Other sizes than the workload's
    4 qubits and 5 layers give the same layout at that size (the cost curve's
    circuits); their symbol vector is 3 n (L + 1) weights, then n L encodings.
    """
    n = n_qubits
    out = []

    def rotations(layer):
        for axis, name in enumerate(AXES):
            out.append([(name, (q,), theta_index(layer, q, axis, n)) for q in range(n)])

    for layer in range(n_layers):
        rotations(layer)
        for a, b in ring(n):
            out.append([("cz", (a, b), None)])
        out.append([("rx", (q,), input_index(layer, q, n, n_layers)) for q in range(n)])
    rotations(n_layers)
    assert (n, n_layers) != (N_QUBITS, N_LAYERS) or len(out) == N_MOMENTS
    return out


def encoded_inputs(lmbd, s, xp=np):
    """x[l, q] = tanh(lambda[l, q] * s[q]), flattened layer-major (20 values);
    with s of shape (B, 4) the result has shape (B, 20). `xp` is the array
    module (numpy, autograd.numpy, ...)."""
    s = xp.asarray(s) if xp is np else s
    tiled = xp.concatenate([s] * N_LAYERS, axis=-1)  # s[q] at position l*4+q
    return xp.tanh(lmbd * tiled)


def symbol_values(theta, lmbd, s):
    """The 92 rotation angles (theta, then the 20 encodings); batched for s of shape (B, 4)."""
    s = np.asarray(s, dtype=float)
    enc = encoded_inputs(np.asarray(lmbd, dtype=float), s)
    th = np.broadcast_to(np.asarray(theta, dtype=float), enc.shape[:-1] + (N_THETA,))
    return np.concatenate([th, enc], axis=-1)


@dataclass
class Workload:
    theta: np.ndarray  # (72,)
    lmbd: np.ndarray  # (20,)
    inputs: np.ndarray  # (16, 4): states s of the DQN batch; inputs[0] is the forward's input
    next_inputs: np.ndarray  # (16, 4): next states s'
    actions: np.ndarray  # (16,) in {0, 1}
    rewards: np.ndarray  # (16,)
    dones: np.ndarray  # (16,) 0.0 or 1.0


def workload(seed=SEED):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0.0, np.pi, N_THETA)
    lmbd = np.ones(N_LAMBDA)
    inputs = rng.uniform(-1.0, 1.0, (BATCH, N_QUBITS))
    next_inputs = rng.uniform(-1.0, 1.0, (BATCH, N_QUBITS))
    actions = rng.integers(0, 2, BATCH)
    rewards = np.ones(BATCH)
    dones = (rng.uniform(size=BATCH) < 0.1).astype(float)
    return Workload(theta, lmbd, inputs, next_inputs, actions, rewards, dones)


def dqn_targets(q_next, rewards, dones, gamma=GAMMA):
    """y = r + gamma * max_a Q_target(s', a) * (1 - done)  (numpy, shape (B,))."""
    return rewards + gamma * np.max(np.asarray(q_next), axis=-1) * (1.0 - dones)


# ---------------------------------------------------------------------------
# Cirq (reference and builder for Cirq and TensorFlow Quantum)


def cirq_circuit(p=None, symbolic=True, values=None):
    """The Cirq circuit, moment by moment; with `p`, `circuit.with_noise(cirq.depolarize(p))`.

    symbolic=True: rotation angles are sympy symbols named `a00`..`a91` (see
    `cirq_symbols`); otherwise `values` (92 angles) are filled in.
    Returns (circuit, qubits).
    """
    import cirq

    qubits = cirq.LineQubit.range(N_QUBITS)
    syms = cirq_symbols() if symbolic else None
    ms = []
    for m in moments():
        ops = []
        for gate, qs, k in m:
            if gate == "cz":
                ops.append(cirq.CZ(qubits[qs[0]], qubits[qs[1]]))
            else:
                angle = syms[k] if symbolic else float(values[k])
                ops.append(getattr(cirq, gate)(angle)(qubits[qs[0]]))
        ms.append(cirq.Moment(ops))
    circuit = cirq.Circuit(ms)
    assert len(circuit) == N_MOMENTS
    if p:
        circuit = circuit.with_noise(cirq.depolarize(p))
        assert len(circuit) == 2 * N_MOMENTS
    return circuit, qubits


def cirq_symbols():
    import sympy

    # Zero-padded so that sorted names (TFQ orders control symbols by name) follow the index.
    return [sympy.Symbol(f"a{k:02d}") for k in range(N_SYMBOLS)]


def cirq_observables(qubits):
    import cirq

    return [cirq.Z(qubits[a]) * cirq.Z(qubits[b]) for a, b in OBSERVABLES]


def cirq_reference(theta, lmbd, inputs, p):
    """Reference expectations, shape (B, 2): Cirq's DensityMatrixSimulator in
    complex128 (split_untangled_states=False, so the result does not depend on
    the order in which factored states are merged), noise by `with_noise`."""
    import cirq

    circuit, qubits = cirq_circuit(p)
    obs = cirq_observables(qubits)
    syms = cirq_symbols()
    sim = cirq.DensityMatrixSimulator(dtype=np.complex128, split_untangled_states=False)
    qmap = {q: i for i, q in enumerate(qubits)}
    out = []
    for vals in symbol_values(theta, lmbd, np.atleast_2d(inputs)):
        resolver = cirq.ParamResolver({s: float(v) for s, v in zip(syms, vals)})
        rho = sim.simulate(circuit, resolver, qubit_order=qubits).final_density_matrix
        out.append([o.expectation_from_density_matrix(rho, qmap).real for o in obs])
    return np.array(out)


def numpy_reference(theta, lmbd, inputs, p):
    """An independent density-matrix simulation in numpy (qubit 0 = most
    significant bit), used to cross-check the Cirq reference itself."""
    I = np.eye(2)
    X = np.array([[0, 1], [1, 0]], dtype=complex)
    Y = np.array([[0, -1j], [1j, 0]])
    Z = np.diag([1.0 + 0j, -1.0])

    def rot(P, a):
        return np.cos(a / 2) * I - 1j * np.sin(a / 2) * P

    def on(q, u):
        mats = [I] * N_QUBITS
        mats[q] = u
        out = mats[0]
        for m in mats[1:]:
            out = np.kron(out, m)
        return out

    dim = 2**N_QUBITS
    paulis = {"rx": X, "ry": Y, "rz": Z}
    bits = (np.arange(dim)[:, None] >> (N_QUBITS - 1 - np.arange(N_QUBITS))[None, :]) & 1
    kraus = [on(q, P) for q in range(N_QUBITS) for P in (X, Y, Z)]
    res = []
    for vals in symbol_values(theta, lmbd, np.atleast_2d(inputs)):
        rho = np.zeros((dim, dim), complex)
        rho[0, 0] = 1
        for m in moments():
            for gate, qs, k in m:
                if gate == "cz":
                    u = np.diag(np.where(bits[:, qs[0]] & bits[:, qs[1]], -1.0, 1.0)).astype(complex)
                else:
                    u = on(qs[0], rot(paulis[gate], vals[k]))
                rho = u @ rho @ u.conj().T
            if p:
                for q in range(N_QUBITS):
                    ks = kraus[3 * q : 3 * q + 3]
                    rho = (1 - p) * rho + p / 3 * sum(K @ rho @ K.conj().T for K in ks)
        row = []
        for a, b in OBSERVABLES:
            zz = np.where(bits[:, a] ^ bits[:, b], -1.0, 1.0)
            row.append(float(np.real(np.sum(np.diag(rho) * zz))))
        res.append(row)
    return np.array(res)
