#!/usr/bin/env python3
"""Golden data for decohere's circuits and noise channels, computed with Cirq.

Writes random noisy circuits (plus the data re-uploading circuit of seed 003)
with their final density matrices, Z-basis probabilities and Pauli
expectations, as simulated by ``cirq.DensityMatrixSimulator`` in complex128.

Usage:
    python gen_circuits.py > circuits.json
    python gen_circuits.py -o circuits.json

Qubits are ``cirq.LineQubit(0..n-1)``; qubit 0 is the most significant bit of
a basis index (Cirq's default order), so ``probabilities[i]`` and
``rho_re[i][j]`` use that order. Everything is seeded: two runs with the same
pinned versions on one machine give byte-identical output (across machines the
Haar-random unitaries can differ in the last bit: numpy's QR goes through the
platform's BLAS).

Every circuit is checked twice: once by Cirq itself (trace, Hermiticity,
probabilities, Cirq's own Pauli expectation) and once by an independent numpy
simulator that reads only the JSON record, so the record alone determines the
numbers (conventions for angles, qubit order, cnot/cphase, Kraus operators and
noise placement are exercised, not assumed).
"""

import argparse
import collections
import json
import sys

import cirq
import numpy as np

SEED = 20250703
N_RANDOM = 72

ONE_QUBIT_GATES = ["rx", "ry", "rz", "h", "x", "y", "z", "s", "u"]
TWO_QUBIT_GATES = ["cz", "cnot", "cphase"]
ALL_GATES = ONE_QUBIT_GATES + TWO_QUBIT_GATES
SINGLE_KINDS = ["depolarize", "amplitude_damp", "phase_damp", "bit_flip", "pauli"]
PLACEMENTS = ["none", "per_moment", "per_gate"]
# Skolik et al.'s noisy-QRL defaults at scale 1 (decohere's HardwareNoise::scaled).
HARDWARE_DEFAULTS = {"single": 0.001, "pair": 0.01, "idle": 0.0003, "readout": 0.01}
MIN_HARDWARE = 8

# Minimum coverage the output must reach; the script fails rather than write less.
MIN_PER_GATE = 20
MIN_PER_CHANNEL = 5
MIN_PER_PLACEMENT = 15
MIN_DEPOLARIZE2 = 5
MIN_SIX_QUBITS = 5

TOL_CIRQ = 1e-12  # our Pauli expectation vs Cirq's
TOL_SPLIT = 1e-13  # split_untangled_states=False vs Cirq's default simulator
TOL_STATE = 1e-10  # trace, Hermiticity, probability sums, independent re-simulation


# ---------------------------------------------------------------------------
# Random draws


def log_uniform(rng, lo, hi):
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def short(x):
    """Noise parameters get 4 significant digits so the file reads well; the
    rounded value is the one simulated."""
    return float(f"{x:.4g}")


def haar_unitary_2x2(rng):
    z = (rng.standard_normal((2, 2)) + 1j * rng.standard_normal((2, 2))) / np.sqrt(2.0)
    q, r = np.linalg.qr(z)
    d = np.diag(r)
    return q * (d / np.abs(d))


def random_gate(rng, name, qubits):
    g = {"gate": name, "qubits": [int(q) for q in qubits]}
    if name in ("rx", "ry", "rz", "cphase"):
        g["angle"] = float(rng.uniform(-2.0 * np.pi, 2.0 * np.pi))
    elif name == "u":
        m = haar_unitary_2x2(rng)
        g["matrix_re"] = [[float(v) for v in row] for row in m.real]
        g["matrix_im"] = [[float(v) for v in row] for row in m.imag]
    return g


def random_moment(rng, n):
    """One moment of gates on disjoint qubits; some qubits may stay idle."""
    perm = [int(q) for q in rng.permutation(n)]
    ops = []
    pos = 0
    while pos < n:
        r = rng.random()
        if n - pos >= 2 and r < 0.35:
            name = TWO_QUBIT_GATES[rng.integers(len(TWO_QUBIT_GATES))]
            # The permutation gives a random control/target order and distance.
            ops.append(random_gate(rng, name, perm[pos : pos + 2]))
            pos += 2
        elif r < 0.88:
            name = ONE_QUBIT_GATES[rng.integers(len(ONE_QUBIT_GATES))]
            ops.append(random_gate(rng, name, [perm[pos]]))
            pos += 1
        else:
            pos += 1  # idle: per_moment noise still reaches it
    if not ops:
        name = ONE_QUBIT_GATES[rng.integers(len(ONE_QUBIT_GATES))]
        ops.append(random_gate(rng, name, [perm[0]]))
    ops.sort(key=lambda g: g["qubits"][0])
    return ops


def random_moments(rng, n):
    n_moments = int(rng.integers(3, 26))
    while True:
        moments = [random_moment(rng, n) for _ in range(n_moments)]
        touched = {q for m in moments for g in m for q in g["qubits"]}
        # with_noise only reaches circuit.all_qubits(), so every qubit needs a gate.
        if touched == set(range(n)):
            return moments


def random_single(rng, kind, big=False, tiny=False):
    if kind == "depolarize":
        if big:
            p = rng.uniform(0.3, 0.7)
        elif tiny:
            p = 0.003
        else:
            p = log_uniform(rng, 0.001, 0.2)
        return {"kind": "depolarize", "p": short(p)}
    if kind in ("amplitude_damp", "phase_damp"):
        g = 0.003 if tiny else log_uniform(rng, 0.001, 0.2)
        return {"kind": kind, "gamma": short(g)}
    if kind == "bit_flip":
        p = 0.003 if tiny else log_uniform(rng, 0.001, 0.2)
        return {"kind": "bit_flip", "p": short(p)}
    if kind == "pauli":
        px, py, pz = (log_uniform(rng, 0.001, 0.2) for _ in range(3))
        if tiny:
            py = 0.003
        return {"kind": "pauli", "px": short(px), "py": short(py), "pz": short(pz)}
    raise ValueError(kind)


def random_observables(rng, n):
    obs = ["Z0", "".join(f"Z{q}" for q in range(n))]
    target = int(rng.integers(3, 9))
    tries = 0
    while len(obs) < target and tries < 1000:
        tries += 1
        support = sorted(int(q) for q in rng.choice(n, size=int(rng.integers(1, n + 1)), replace=False))
        s = "".join("XYZ"[rng.integers(3)] + str(q) for q in support)
        if s not in obs:
            obs.append(s)
    return obs


# ---------------------------------------------------------------------------
# JSON record -> Cirq


def cirq_gate_op(g, qs):
    name, q = g["gate"], [qs[i] for i in g["qubits"]]
    if name == "rx":
        return cirq.rx(g["angle"]).on(*q)
    if name == "ry":
        return cirq.ry(g["angle"]).on(*q)
    if name == "rz":
        return cirq.rz(g["angle"]).on(*q)
    if name == "h":
        return cirq.H.on(*q)
    if name == "x":
        return cirq.X.on(*q)
    if name == "y":
        return cirq.Y.on(*q)
    if name == "z":
        return cirq.Z.on(*q)
    if name == "s":
        return cirq.S.on(*q)
    if name == "u":
        m = np.array(g["matrix_re"], dtype=np.float64) + 1j * np.array(g["matrix_im"], dtype=np.float64)
        return cirq.MatrixGate(m).on(*q)
    if name == "cz":
        return cirq.CZ.on(*q)
    if name == "cnot":
        return cirq.CNOT.on(*q)
    if name == "cphase":
        return cirq.cphase(g["angle"]).on(*q)
    raise ValueError(name)


def cirq_single(ch):
    k = ch["kind"]
    if k == "depolarize":
        return cirq.depolarize(ch["p"])
    if k == "amplitude_damp":
        return cirq.amplitude_damp(ch["gamma"])
    if k == "phase_damp":
        return cirq.phase_damp(ch["gamma"])
    if k == "bit_flip":
        return cirq.bit_flip(ch["p"])
    if k == "pauli":
        return cirq.asymmetric_depolarize(p_x=ch["px"], p_y=ch["py"], p_z=ch["pz"])
    raise ValueError(k)


def cirq_pair(ch):
    assert ch["kind"] == "depolarize2"
    return cirq.depolarize(ch["p"], n_qubits=2)


def cirq_circuit(rec):
    qs = cirq.LineQubit.range(rec["n_qubits"])
    clean = cirq.Circuit([cirq.Moment(cirq_gate_op(g, qs) for g in m) for m in rec["moments"]])
    noise = rec["noise"]
    if noise["placement"] == "none":
        return clean, qs
    if noise["placement"] == "hardware":
        return cirq_hardware(rec, qs), qs
    single = cirq_single(noise["single"])
    if noise["placement"] == "per_moment":
        return clean.with_noise(single), qs
    assert noise["placement"] == "per_gate"
    pair = cirq_pair(noise["pair"]) if noise["pair"] is not None else None
    moments = []
    for m in rec["moments"]:
        moments.append(cirq.Moment(cirq_gate_op(g, qs) for g in m))
        noise_ops = []
        for g in m:
            q = [qs[i] for i in g["qubits"]]
            if len(q) == 1:
                noise_ops.append(single.on(q[0]))
            elif pair is not None:
                noise_ops.append(pair.on(q[0], q[1]))
            else:
                noise_ops.extend(single.on(x) for x in q)
        moments.append(cirq.Moment(noise_ops))
    return cirq.Circuit(moments), qs


def cirq_hardware(rec, qs):
    """After each moment: gate errors (single after 1-qubit gates, pair after 2-qubit gates), then idle on
    every qubit; after the last moment, readout on every qubit. Each group is its own Cirq moment, so the
    order is explicit."""
    noise = rec["noise"]
    single, pair = cirq_single(noise["single"]), cirq_pair(noise["pair"])
    idle, readout = cirq_single(noise["idle"]), cirq_single(noise["readout"])
    moments = []
    for m in rec["moments"]:
        moments.append(cirq.Moment(cirq_gate_op(g, qs) for g in m))
        gate_noise = []
        for g in m:
            q = [qs[i] for i in g["qubits"]]
            gate_noise.append(single.on(q[0]) if len(q) == 1 else pair.on(q[0], q[1]))
        moments.append(cirq.Moment(gate_noise))
        moments.append(cirq.Moment(idle.on(q) for q in qs))
    moments.append(cirq.Moment(readout.on(q) for q in qs))
    return cirq.Circuit(moments)


# ---------------------------------------------------------------------------
# Independent numpy reference (reads only the JSON record)

I2 = np.eye(2, dtype=np.complex128)
PX = np.array([[0, 1], [1, 0]], dtype=np.complex128)
PY = np.array([[0, -1j], [1j, 0]], dtype=np.complex128)
PZ = np.array([[1, 0], [0, -1]], dtype=np.complex128)
PAULI = {"I": I2, "X": PX, "Y": PY, "Z": PZ}


def np_gate_matrix(g):
    name = g["gate"]
    if name in ("rx", "ry", "rz"):
        p = {"rx": PX, "ry": PY, "rz": PZ}[name]
        a = g["angle"]
        return np.cos(a / 2) * I2 - 1j * np.sin(a / 2) * p
    if name == "h":
        return np.array([[1, 1], [1, -1]], dtype=np.complex128) / np.sqrt(2)
    if name in ("x", "y", "z"):
        return PAULI[name.upper()]
    if name == "s":
        return np.diag([1, 1j]).astype(np.complex128)
    if name == "u":
        return np.array(g["matrix_re"]) + 1j * np.array(g["matrix_im"])
    if name == "cz":
        return np.diag([1, 1, 1, -1]).astype(np.complex128)
    if name == "cnot":
        return np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], dtype=np.complex128)
    if name == "cphase":
        return np.diag([1, 1, 1, np.exp(1j * g["angle"])])
    raise ValueError(name)


def np_kraus_single(ch):
    k = ch["kind"]
    if k == "depolarize":
        p = ch["p"]
        return [np.sqrt(1 - p) * I2] + [np.sqrt(p / 3) * m for m in (PX, PY, PZ)]
    if k == "amplitude_damp":
        g = ch["gamma"]
        return [np.array([[1, 0], [0, np.sqrt(1 - g)]]), np.array([[0, np.sqrt(g)], [0, 0]])]
    if k == "phase_damp":
        g = ch["gamma"]
        return [np.array([[1, 0], [0, np.sqrt(1 - g)]]), np.array([[0, 0], [0, np.sqrt(g)]])]
    if k == "bit_flip":
        p = ch["p"]
        return [np.sqrt(1 - p) * I2, np.sqrt(p) * PX]
    if k == "pauli":
        px, py, pz = ch["px"], ch["py"], ch["pz"]
        return [np.sqrt(1 - px - py - pz) * I2, np.sqrt(px) * PX, np.sqrt(py) * PY, np.sqrt(pz) * PZ]
    raise ValueError(k)


def np_kraus_pair(ch):
    p = ch["p"]
    out = []
    for a in "IXYZ":
        for b in "IXYZ":
            w = 1 - p if a + b == "II" else p / 15
            out.append(np.sqrt(w) * np.kron(PAULI[a], PAULI[b]))
    return out


def embed(m, targets, n):
    """Full 2^n matrix of an operator on `targets` (targets[0] is the most
    significant of the operator's own indices; qubit 0 is the overall MSB)."""
    k = len(targets)
    t = m.reshape([2] * (2 * k))
    # Operator on the targets (kron) identity on the rest, then move the axes home.
    rest = [q for q in range(n) if q not in targets]
    perm = list(targets) + rest
    ident_rest = np.eye(2 ** len(rest), dtype=np.complex128)
    big = np.kron(t.reshape(2**k, 2**k), ident_rest).reshape([2] * (2 * n))
    inv = np.argsort(perm)
    big = big.transpose(list(inv) + [n + i for i in inv])
    return big.reshape(2**n, 2**n)


def np_apply_channel(rho, kraus, targets, n):
    out = np.zeros_like(rho)
    for k in kraus:
        K = embed(np.asarray(k, dtype=np.complex128), targets, n)
        out += K @ rho @ K.conj().T
    return out


def np_simulate(rec):
    n = rec["n_qubits"]
    rho = np.zeros((2**n, 2**n), dtype=np.complex128)
    rho[0, 0] = 1.0
    noise = rec["noise"]
    single = np_kraus_single(noise["single"]) if noise["single"] is not None else None
    pair = np_kraus_pair(noise["pair"]) if noise["pair"] is not None else None
    hardware = noise["placement"] == "hardware"
    for m in rec["moments"]:
        for g in m:
            U = embed(np_gate_matrix(g), g["qubits"], n)
            rho = U @ rho @ U.conj().T
        if hardware:
            for g in m:
                rho = np_apply_channel(rho, single if len(g["qubits"]) == 1 else pair, g["qubits"], n)
            for q in range(n):
                rho = np_apply_channel(rho, np_kraus_single(noise["idle"]), [q], n)
        if noise["placement"] == "per_moment":
            for q in range(n):
                rho = np_apply_channel(rho, single, [q], n)
        elif noise["placement"] == "per_gate":
            for g in m:
                if len(g["qubits"]) == 1:
                    rho = np_apply_channel(rho, single, g["qubits"], n)
                elif pair is not None:
                    rho = np_apply_channel(rho, pair, g["qubits"], n)
                else:
                    for q in g["qubits"]:
                        rho = np_apply_channel(rho, single, [q], n)
    if hardware:
        for q in range(n):
            rho = np_apply_channel(rho, np_kraus_single(noise["readout"]), [q], n)
    return rho


def parse_pauli(s):
    """'X0Z2' -> [('X', 0), ('Z', 2)], checking the canonical format."""
    out = []
    i = 0
    while i < len(s):
        letter = s[i]
        assert letter in "XYZ", s
        j = i + 1
        while j < len(s) and s[j].isdigit():
            j += 1
        out.append((letter, int(s[i + 1 : j])))
        i = j
    qs = [q for _, q in out]
    assert qs == sorted(set(qs)), f"qubits must ascend without repeats: {s}"
    return out


def pauli_matrix(s, n):
    ops = dict((q, l) for l, q in parse_pauli(s))
    m = np.array([[1.0 + 0j]])
    for q in range(n):  # qubit 0 first = most significant
        m = np.kron(m, PAULI[ops.get(q, "I")])
    return m


# ---------------------------------------------------------------------------
# Simulation and checks


# split_untangled_states=False: with Cirq's default (True) the order in which
# factored states are merged varies between runs (objects in id-hashed sets), so
# results differ in the last bit and the output is not byte-reproducible. The
# default simulator is still run and must agree within TOL_SPLIT.
SIM = cirq.DensityMatrixSimulator(dtype=np.complex128, split_untangled_states=False)
SIM_DEFAULT = cirq.DensityMatrixSimulator(dtype=np.complex128)


def simulate(rec):
    n = rec["n_qubits"]
    circuit, qs = cirq_circuit(rec)
    assert circuit.all_qubits() == set(qs), rec["name"]
    rho = SIM.simulate(circuit, qubit_order=qs).final_density_matrix
    rho = np.asarray(rho, dtype=np.complex128)
    rho_default = SIM_DEFAULT.simulate(circuit, qubit_order=qs).final_density_matrix
    assert np.max(np.abs(rho - rho_default)) < TOL_SPLIT, rec["name"]

    assert abs(np.trace(rho) - 1) < TOL_STATE, rec["name"]
    assert np.max(np.abs(rho - rho.conj().T)) < TOL_STATE, rec["name"]
    assert np.min(np.linalg.eigvalsh((rho + rho.conj().T) / 2)) > -TOL_STATE, rec["name"]
    probs = np.real(np.diag(rho))
    assert abs(probs.sum() - 1) < TOL_STATE, rec["name"]
    assert probs.min() > -TOL_STATE, rec["name"]

    qmap = {q: i for i, q in enumerate(qs)}
    exps = []
    for s in rec["observables"]:
        P = pauli_matrix(s, n)
        ps = cirq.PauliString({qs[q]: getattr(cirq, l) for l, q in parse_pauli(s)})
        assert np.allclose(ps.matrix(qs), P, atol=0, rtol=0), s
        e = float(np.real(np.trace(rho @ P)))
        e_cirq = ps.expectation_from_density_matrix(rho, qmap)
        assert abs(e - np.real(e_cirq)) < TOL_CIRQ, (rec["name"], s, e, e_cirq)
        assert abs(np.imag(e_cirq)) < TOL_CIRQ, (rec["name"], s, e_cirq)
        exps.append(e)

    # The record alone must reproduce Cirq's result.
    rho_ref = np_simulate(rec)
    assert np.max(np.abs(rho - rho_ref)) < TOL_STATE, (rec["name"], np.max(np.abs(rho - rho_ref)))

    # Without noise the density matrix must be the pure state Cirq's statevector simulator gives.
    if rec["noise"]["placement"] == "none":
        psi = cirq.final_state_vector(circuit, qubit_order=qs, dtype=np.complex128)
        assert np.max(np.abs(rho - np.outer(psi, psi.conj()))) < TOL_STATE, rec["name"]

    rec["expectations"] = exps
    rec["probabilities"] = [float(p) for p in probs]
    if n <= 3:
        rec["rho_re"] = [[float(v) for v in row] for row in rho.real]
        rec["rho_im"] = [[float(v) for v in row] for row in rho.imag]
    return rec


def check_moments(rec):
    n = rec["n_qubits"]
    touched = set()
    for m in rec["moments"]:
        assert m, rec["name"]
        used = [q for g in m for q in g["qubits"]]
        assert len(used) == len(set(used)), f"{rec['name']}: overlapping qubits in a moment"
        assert all(0 <= q < n for q in used)
        for g in m:
            assert g["gate"] in ALL_GATES
            assert len(g["qubits"]) == (2 if g["gate"] in TWO_QUBIT_GATES else 1)
        touched.update(used)
    assert touched == set(range(n)), f"{rec['name']}: idle qubit"


# ---------------------------------------------------------------------------
# Circuits


def record(name, n, moments, placement, single, pair, observables):
    return {
        "name": name,
        "n_qubits": n,
        "moments": moments,
        "noise": {"placement": placement, "single": single, "pair": pair},
        "observables": observables,
    }


def random_circuits(rng):
    recs = []
    noisy_index = 0
    per_gate_index = 0
    depolarize_index = 0
    for i in range(N_RANDOM):
        n = 2 + i % 5
        placement = PLACEMENTS[i % 3]
        moments = random_moments(rng, n)
        single = pair = None
        if placement != "none":
            kind = SINGLE_KINDS[noisy_index % len(SINGLE_KINDS)]
            noisy_index += 1
            big = tiny = False
            if kind == "depolarize":
                big = depolarize_index % 3 == 2
                tiny = depolarize_index % 5 == 0
                depolarize_index += 1
            else:
                tiny = noisy_index % 7 == 0
            single = random_single(rng, kind, big=big, tiny=tiny)
            if kind == "depolarize" and depolarize_index == 4:
                single = {"kind": "depolarize", "p": 0.75}  # fully depolarizing edge case
            if placement == "per_gate":
                if per_gate_index % 2 == 0:
                    p2 = 0.5 if per_gate_index == 6 else short(log_uniform(rng, 0.001, 0.2))
                    pair = {"kind": "depolarize2", "p": p2}
                per_gate_index += 1
        recs.append(record(f"c{i:03d}", n, moments, placement, single, pair, random_observables(rng, n)))
    return recs


def reupload_moments(rng, n, layers):
    """Seed 003's data re-uploading circuit with random weights and encodings."""

    def rot(name):
        return [{"gate": name, "qubits": [q], "angle": float(rng.uniform(-np.pi, np.pi))} for q in range(n)]

    if n == 2:
        ring = [[(0, 1)]]
    else:
        ring = [[(q, q + 1)] for q in range(n - 1)] + [[(0, n - 1)]]
    moments = []
    for _ in range(layers):
        moments += [rot("rx"), rot("ry"), rot("rz")]
        moments += [[{"gate": "cz", "qubits": [a, b]} for a, b in m] for m in ring]
        # Encoded inputs are tanh(lambda * s), so they live in (-1, 1).
        moments.append(
            [{"gate": "rx", "qubits": [q], "angle": float(np.tanh(rng.uniform(-2.0, 2.0)))} for q in range(n)]
        )
    moments += [rot("rx"), rot("ry"), rot("rz")]
    return moments


def reupload_circuits(rng):
    m4 = reupload_moments(rng, 4, 5)
    assert len(m4) == 43
    obs4 = ["Z0Z1", "Z2Z3", "Z0", "Z1", "Z2", "Z3", "Z0Z1Z2Z3"]
    m2 = reupload_moments(rng, 2, 3)
    assert len(m2) == 3 * 5 + 3
    obs2 = ["Z0", "Z1", "Z0Z1", "X0X1", "Y0Z1"]
    dep = lambda p: {"kind": "depolarize", "p": p}  # noqa: E731
    return [
        record("reupload_n4_l5", 4, m4, "none", None, None, obs4),
        record("reupload_n4_l5_p0.003", 4, m4, "per_moment", dep(0.003), None, obs4),
        record("reupload_n4_l5_p0.01", 4, m4, "per_moment", dep(0.01), None, obs4),
        record("reupload_n2_l3_p0.05", 2, m2, "per_moment", dep(0.05), None, obs2),
    ]


def hardware_record(name, n, moments, noise, observables):
    return {
        "name": name,
        "n_qubits": n,
        "moments": moments,
        "noise": {"placement": "hardware", **noise},
        "observables": observables,
    }


def scaled_hardware(scale):
    return {
        "single": {"kind": "depolarize", "p": HARDWARE_DEFAULTS["single"] * scale},
        "pair": {"kind": "depolarize2", "p": HARDWARE_DEFAULTS["pair"] * scale},
        "idle": {"kind": "amplitude_damp", "gamma": HARDWARE_DEFAULTS["idle"] * scale},
        "readout": {"kind": "bit_flip", "p": HARDWARE_DEFAULTS["readout"] * scale},
    }


def hardware_circuits(rng, reupload):
    """Hardware-like noise: seed 003's circuit under the scaled defaults, and random circuits with strong
    random channels (every single-qubit kind as the idling error) so that the order of channels meeting on
    a qubit shows. Drawn after every other circuit, so adding them changed none of those."""
    m4 = next(r for r in reupload if r["name"] == "reupload_n4_l5")
    recs = [
        hardware_record(f"reupload_n4_l5_hardware{s}", 4, m4["moments"], scaled_hardware(s), m4["observables"])
        for s in (1, 2, 20)
    ]
    for i in range(2 * len(SINGLE_KINDS)):
        n = 2 + i % 5
        noise = {
            "single": random_single(rng, "depolarize"),
            "pair": {"kind": "depolarize2", "p": short(log_uniform(rng, 0.01, 0.2))},
            "idle": random_single(rng, SINGLE_KINDS[i % len(SINGLE_KINDS)]),
            "readout": random_single(rng, "bit_flip"),
        }
        moments = random_moments(rng, n)
        recs.append(hardware_record(f"h{i:03d}", n, moments, noise, random_observables(rng, n)))
    return recs


# ---------------------------------------------------------------------------


def coverage(recs):
    gates = collections.Counter()
    channels = collections.Counter()
    placements = collections.Counter()
    qubits = collections.Counter()
    for r in recs:
        for m in r["moments"]:
            for g in m:
                gates[g["gate"]] += 1
        placements[r["noise"]["placement"]] += 1
        if r["noise"]["single"] is not None:
            channels[r["noise"]["single"]["kind"]] += 1
        if r["noise"]["pair"] is not None:
            channels[r["noise"]["pair"]["kind"]] += 1
        qubits[r["n_qubits"]] += 1
    return gates, channels, placements, qubits


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", help="output file (default: stdout)")
    args = ap.parse_args()

    rng = np.random.default_rng(SEED)
    recs = random_circuits(rng) + reupload_circuits(rng)
    recs += hardware_circuits(rng, recs)
    assert len({r["name"] for r in recs}) == len(recs)
    for r in recs:
        check_moments(r)
        simulate(r)

    gates, channels, placements, qubits = coverage(recs)
    rnd = [r for r in recs if r["name"].startswith("c")]
    hw = [r for r in recs if r["noise"]["placement"] == "hardware"]
    assert len(hw) >= MIN_HARDWARE and {r["noise"]["idle"]["kind"] for r in hw} == set(SINGLE_KINDS)
    rgates = coverage(rnd)[0]
    assert len(rnd) >= 60
    assert all(rgates[g] >= MIN_PER_GATE for g in ALL_GATES), rgates
    assert all(channels[k] >= MIN_PER_CHANNEL for k in SINGLE_KINDS), channels
    assert channels["depolarize2"] >= MIN_DEPOLARIZE2, channels
    assert all(placements[p] >= MIN_PER_PLACEMENT for p in PLACEMENTS), placements
    assert qubits[6] >= MIN_SIX_QUBITS and set(qubits) == {2, 3, 4, 5, 6}, qubits

    out = {
        "generator": "gen_circuits.py",
        "cirq_version": cirq.__version__,
        "numpy_version": np.__version__,
        "circuits": recs,
    }
    # One circuit per line: compact, and diffs show which circuit changed.
    head = json.dumps({k: v for k, v in out.items() if k != "circuits"}, allow_nan=False)[:-1]
    lines = [json.dumps(r, separators=(",", ":"), allow_nan=False) for r in recs]
    text = head + ',\n "circuits": [\n' + ",\n".join(lines) + "\n]}\n"
    assert json.loads(text) == json.loads(json.dumps(out))

    if args.output:
        with open(args.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)

    err = sys.stderr
    print(f"circuits: {len(recs)} ({len(rnd)} random, {len(recs) - len(rnd) - len(hw)} re-uploading, {len(hw)} hardware)", file=err)
    print("gates (all circuits): " + ", ".join(f"{g}={gates[g]}" for g in ALL_GATES), file=err)
    print("gates (random only):  " + ", ".join(f"{g}={rgates[g]}" for g in ALL_GATES), file=err)
    print("channels (circuits):  " + ", ".join(f"{k}={channels[k]}" for k in SINGLE_KINDS + ["depolarize2"]), file=err)
    print("placements:           " + ", ".join(f"{p}={placements[p]}" for p in PLACEMENTS), file=err)
    print("qubits:               " + ", ".join(f"n={n}: {qubits[n]}" for n in sorted(qubits)), file=err)
    print(f"moments: {min(len(r['moments']) for r in rnd)}..{max(len(r['moments']) for r in rnd)} (random)", file=err)
    print(f"bytes: {len(text.encode())}", file=err)


if __name__ == "__main__":
    main()
