#!/usr/bin/env python3
"""Golden data for decohere's policy models, computed with Cirq.

Two policies of issue 13, each with fixed parameters, on a few CartPole states
divided by the TensorFlow Quantum tutorial's state bounds [2.4, 2.5, 0.21, 2.5],
noiseless and under ``circuit.with_noise(cirq.depolarize(0.01))``:

- ``softmax_pqc_n4_l5``: the softmax-PQC of the TFQ REINFORCE tutorial (Jerbi et
  al. 2021): 5 layers of [RX][RY][RZ], the CZ ring, [RX(lambda*s)] (identity
  encoding), then a final [RX][RY][RZ]; one observable Z0Z1Z2Z3 shared by the two
  actions through the weights w (the tutorial's ``Alternating`` layer), so the
  preferences are z_a = w_a * <Z0Z1Z2Z3> and pi = softmax(beta * z), beta = 1.
- ``hqc_n4_l7``: seed 002's hybrid circuit: 7 layers of [RX(lambda*s)], a
  CZPowGate(exponent=phi/pi) on every pair (0,1), (0,2), (0,3), (1,2), (1,3),
  (2,3), then [RX][RY][RZ]; no final rotations. The four <Z_i> feed a dense head
  W f + b with three rows: two policy preferences and one value;
  pi = softmax(beta * preferences), beta = 1.

The circuits are built the way the TFQ tutorial builds them: each block is its
own ``cirq.Circuit`` (Cirq's default EARLIEST strategy packs the gates inside
it) appended with ``+=``. They are simulated by
``cirq.DensityMatrixSimulator(dtype=np.complex128, split_untangled_states=False)``
(byte-reproducible; Cirq's default simulator must agree within 1e-13), checked
against Cirq's own Pauli expectation, against the statevector simulator without
noise, and against the independent numpy simulator of ``gen_circuits.py`` run on
the moments read back from the Cirq circuit.

Usage:
    python gen_policies.py -o policies.json
"""

import argparse
import json
import sys

import cirq
import numpy as np

import gen_circuits

SEED = 20251215
STATE_BOUNDS = [2.4, 2.5, 0.21, 2.5]
BETA = 1.0
NOISES = [None, 0.01]
TOL_SPLIT = 1e-13
TOL_CIRQ = 1e-12
TOL_STATE = 1e-10

SIM = cirq.DensityMatrixSimulator(dtype=np.complex128, split_untangled_states=False)
SIM_DEFAULT = cirq.DensityMatrixSimulator(dtype=np.complex128)


def pairs(n):
    return [(i, j) for i in range(n) for j in range(i + 1, n)]


def one_qubit_rotation(q, t):
    return [cirq.rx(t[0]).on(q), cirq.ry(t[1]).on(q), cirq.rz(t[2]).on(q)]


def entangling_layer(qs):
    """The TFQ tutorial's CZ ring."""
    cz = [cirq.CZ(a, b) for a, b in zip(qs, qs[1:])]
    cz += [cirq.CZ(qs[0], qs[-1])] if len(qs) != 2 else []
    return cz


def softmax_pqc_circuit(qs, p, s):
    layers = len(p["lambda"])
    c = cirq.Circuit()
    for l in range(layers):
        c += cirq.Circuit(one_qubit_rotation(q, p["theta"][l][i]) for i, q in enumerate(qs))
        c += entangling_layer(qs)
        c += cirq.Circuit(cirq.rx(p["lambda"][l][i] * s[i]).on(q) for i, q in enumerate(qs))
    c += cirq.Circuit(one_qubit_rotation(q, p["theta"][layers][i]) for i, q in enumerate(qs))
    return c


def hqc_circuit(qs, p, s):
    c = cirq.Circuit()
    for l in range(len(p["lambda"])):
        c += cirq.Circuit(cirq.rx(p["lambda"][l][i] * s[i]).on(q) for i, q in enumerate(qs))
        c += cirq.Circuit(
            cirq.CZPowGate(exponent=p["phi"][l][k] / np.pi).on(qs[a], qs[b]) for k, (a, b) in enumerate(pairs(len(qs)))
        )
        c += cirq.Circuit(one_qubit_rotation(q, p["theta"][l][i]) for i, q in enumerate(qs))
    return c


def moments_of(circuit, qs):
    """The circuit as gen_circuits.py's JSON moments, for its independent numpy simulator."""
    out = []
    for m in circuit:
        gates = []
        for op in m.operations:
            g, q = op.gate, [qs.index(x) for x in op.qubits]
            if isinstance(g, (cirq.Rx, cirq.Ry, cirq.Rz)):
                name = {cirq.Rx: "rx", cirq.Ry: "ry", cirq.Rz: "rz"}[type(g)]
                gates.append({"gate": name, "qubits": q, "angle": float(g._rads)})
            elif isinstance(g, cirq.CZPowGate):
                assert g.global_shift == 0
                gates.append({"gate": "cphase", "qubits": q, "angle": float(g.exponent * np.pi)})
            else:
                raise ValueError(g)
        out.append(gates)
    return out


def softmax(z, beta):
    x = beta * np.asarray(z, dtype=np.float64)
    e = np.exp(x - x.max())
    return e / e.sum()


def simulate(circuit, qs, observables, p):
    noisy = circuit if p is None else circuit.with_noise(cirq.depolarize(p))
    rho = np.asarray(SIM.simulate(noisy, qubit_order=qs).final_density_matrix, dtype=np.complex128)
    rho_default = np.asarray(SIM_DEFAULT.simulate(noisy, qubit_order=qs).final_density_matrix, dtype=np.complex128)
    assert np.max(np.abs(rho - rho_default)) < TOL_SPLIT
    assert abs(np.trace(rho) - 1) < TOL_STATE
    n = len(qs)
    rec = {"n_qubits": n, "moments": moments_of(circuit, qs), "noise": noise_record(p)}
    rho_ref = gen_circuits.np_simulate(rec)
    assert np.max(np.abs(rho - rho_ref)) < TOL_STATE, np.max(np.abs(rho - rho_ref))
    if p is None:
        psi = cirq.final_state_vector(circuit, qubit_order=qs, dtype=np.complex128)
        assert np.max(np.abs(rho - np.outer(psi, psi.conj()))) < TOL_STATE
    qmap = {q: i for i, q in enumerate(qs)}
    exps = []
    for s in observables:
        ps = cirq.PauliString({qs[q]: getattr(cirq, l) for l, q in gen_circuits.parse_pauli(s)})
        e = float(np.real(np.trace(rho @ gen_circuits.pauli_matrix(s, n))))
        e_cirq = ps.expectation_from_density_matrix(rho, qmap)
        assert abs(e - np.real(e_cirq)) < TOL_CIRQ and abs(np.imag(e_cirq)) < TOL_CIRQ
        exps.append(e)
    return exps


def noise_record(p):
    if p is None:
        return {"placement": "none", "single": None, "pair": None}
    return {"placement": "per_moment", "single": {"kind": "depolarize", "p": p}, "pair": None}


def rounded(a):
    """Parameters get 6 decimals so the file reads well; the rounded values are the ones simulated."""
    return np.round(np.asarray(a, dtype=np.float64), 6).tolist()


def states(rng, count):
    b = np.asarray(STATE_BOUNDS)
    out = [[0.0, 0.0, 0.0, 0.0]] + [rounded(rng.uniform(-b, b)) for _ in range(count - 1)]
    return out


def scaled(s):
    return [x / b for x, b in zip(s, STATE_BOUNDS)]


def softmax_pqc_records(rng):
    n, layers = 4, 5
    p = {
        "lambda": rounded(rng.uniform(0.5, 1.5, (layers, n))),
        "theta": rounded(rng.uniform(0.0, np.pi, (layers + 1, n, 3))),
        "w": rounded([1.0 + rng.uniform(-0.3, 0.3), -1.0 + rng.uniform(-0.3, 0.3)]),
    }
    qs = cirq.LineQubit.range(n)
    obs = ["Z0Z1Z2Z3", "Z0Z1Z2Z3"]
    ss = states(rng, 4)
    recs = []
    for noise in NOISES:
        samples = []
        moments = None
        for s in ss:
            c = softmax_pqc_circuit(qs, p, scaled(s))
            moments = len(c)
            e = simulate(c, qs, obs, noise)
            z = [p["w"][a] * e[a] for a in range(2)]
            samples.append(
                {"state": s, "expectations": e, "preferences": z, "probabilities": softmax(z, BETA).tolist()}
            )
        assert moments == layers * 8 + 3
        name = "softmax_pqc_n4_l5" + ("" if noise is None else f"_p{noise}")
        recs.append(
            {
                "name": name,
                "model": "softmax_pqc",
                "n_qubits": n,
                "layers": layers,
                "moments": moments,
                "noise": noise_record(noise),
                "state_bounds": STATE_BOUNDS,
                "beta": BETA,
                "observables": obs,
                "params": p,
                "samples": samples,
            }
        )
    return recs


def hqc_records(rng):
    n, layers = 4, 7
    p = {
        "lambda": rounded(rng.uniform(0.5, 1.5, (layers, n))),
        "phi": rounded(rng.uniform(0.0, np.pi, (layers, len(pairs(n))))),
        "theta": rounded(rng.uniform(0.0, np.pi, (layers, n, 3))),
    }
    head = {"W": rounded(rng.uniform(-1.0, 1.0, (3, n))), "b": rounded(rng.uniform(-0.2, 0.2, 3))}
    qs = cirq.LineQubit.range(n)
    obs = [f"Z{q}" for q in range(n)]
    ss = states(rng, 4)
    recs = []
    for noise in NOISES:
        samples = []
        moments = None
        for s in ss:
            c = hqc_circuit(qs, p, scaled(s))
            moments = len(c)
            e = simulate(c, qs, obs, noise)
            out = (np.asarray(head["W"]) @ np.asarray(e) + np.asarray(head["b"])).tolist()
            samples.append(
                {
                    "state": s,
                    "expectations": e,
                    "outputs": out,
                    "probabilities": softmax(out[:2], BETA).tolist(),
                    "value": out[2],
                }
            )
        assert moments == 63, moments
        name = "hqc_n4_l7" + ("" if noise is None else f"_p{noise}")
        recs.append(
            {
                "name": name,
                "model": "hqc",
                "n_qubits": n,
                "layers": layers,
                "moments": moments,
                "noise": noise_record(noise),
                "state_bounds": STATE_BOUNDS,
                "beta": BETA,
                "observables": obs,
                "params": p,
                "head": head,
                "samples": samples,
            }
        )
    return recs


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", help="output file (default: stdout)")
    args = ap.parse_args()
    rng = np.random.default_rng(SEED)
    recs = softmax_pqc_records(rng) + hqc_records(rng)
    out = {
        "generator": "gen_policies.py",
        "cirq_version": cirq.__version__,
        "numpy_version": np.__version__,
        "policies": recs,
    }
    head = json.dumps({k: v for k, v in out.items() if k != "policies"}, allow_nan=False)[:-1]
    lines = [json.dumps(r, separators=(",", ":"), allow_nan=False) for r in recs]
    text = head + ',\n "policies": [\n' + ",\n".join(lines) + "\n]}\n"
    assert json.loads(text) == json.loads(json.dumps(out))
    if args.output:
        with open(args.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    print(f"policies: {len(recs)}, samples: {sum(len(r['samples']) for r in recs)}, bytes: {len(text)}", file=sys.stderr)


if __name__ == "__main__":
    main()
