#!/usr/bin/env python3
"""PennyLane (default.mixed) doing what `cargo bench -p decohere-core --bench training -- ppo_episode` times:
one PPO training iteration of seed 002's HQC — a 100-step episode (one policy evaluation per step, an action
sampled from it) and its update, 3 epochs over the episode, each a loss over the 100 steps, its gradient and
an Adam step — noiseless and under depolarize(p) on every qubit after every moment (decohere's per-moment
placement, cirq's ``circuit.with_noise``).

The circuit is seed 002's: 7 layers of [RX(lambda*s)], ControlledPhaseShift(phi) on every pair, then
[RX][RY][RZ]; the four <Z_i> feed a dense head with two policy rows and one value row (169 parameters). Its
moments are the ones cirq's EARLIEST strategy packs (9 per layer: the six pairs take five), which is where the
noise goes. Before timing, the script checks that its <Z_i> and outputs equal the Cirq golden file
(tests/golden/policies.json, hqc_n4_l7 and hqc_n4_l7_p0.01) to 1e-10.

The update is seed 002's PPO (decohere's PpoConfig::SEED002_QUANTUM): discounted returns (gamma 0.99)
normalised per episode as value targets, advantages target - V(act time), clipped surrogate (0.2), value
loss weight 0.9, no entropy, Adam lr 0.005 with gradient-norm clipping 0.5. Gradients are PennyLane's
backpropagation through default.mixed with autograd, the 100 steps of a loss as one broadcast execution.

    tests/peers/.venv/bin/python tests/peers/ppo_hqc.py [--repeats 3] [--noise 0.003] [--threads 1]

Prints one JSON line per setting: {"peer", "workload", "noise", "median_s", "runs"}. Divide by the criterion
medians of `ppo_episode100_hqc_{statevector_noiseless,density_p0.003}_f64` for the ratio.
"""
import argparse
import json
import os
import pathlib
import statistics
import sys
import time

GOLDEN = pathlib.Path(__file__).resolve().parents[1] / "golden" / "policies.json"
N, LAYERS, STEPS, EPOCHS = 4, 7, 100, 3
GAMMA, CLIP, CRITIC, LR, CLIP_NORM = 0.99, 0.2, 0.9, 0.005, 0.5
PAIRS = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
# cirq's EARLIEST packing of the pairs in that order (checked against cirq in check_moments).
PAIR_MOMENTS = [[(0, 1)], [(0, 2)], [(0, 3), (1, 2)], [(1, 3)], [(2, 3)]]


def build(qml, noise):
    dev = qml.device("default.mixed", wires=N)

    def moment_noise():
        if noise:
            for q in range(N):
                qml.DepolarizingChannel(noise, wires=q)

    @qml.qnode(dev, interface="autograd", diff_method="backprop")
    def circuit(lam, phi, theta, s):
        for l in range(LAYERS):
            for q in range(N):
                qml.RX(lam[l, q] * s[..., q], wires=q)
            moment_noise()
            for moment in PAIR_MOMENTS:
                for a, b in moment:
                    qml.ControlledPhaseShift(phi[l, PAIRS.index((a, b))], wires=[a, b])
                moment_noise()
            for k, gate in enumerate((qml.RX, qml.RY, qml.RZ)):
                for q in range(N):
                    gate(theta[l, q, k], wires=q)
                moment_noise()
        return [qml.expval(qml.PauliZ(q)) for q in range(N)]

    return circuit


def outputs(np, circuit, params, s):
    lam, phi, theta, w, b = params
    f = np.stack(circuit(lam, phi, theta, s), axis=-1)
    return f @ w.T + b


def check_moments(cirq):
    qs = cirq.LineQubit.range(N)
    c = cirq.Circuit(cirq.CZPowGate(exponent=0.3).on(qs[a], qs[b]) for a, b in PAIRS)
    got = [sorted(tuple(qs.index(q) for q in op.qubits) for op in m.operations) for m in c]
    assert got == [sorted(m) for m in PAIR_MOMENTS], got


def check_golden(qml, np):
    for rec in json.loads(GOLDEN.read_text())["policies"]:
        if rec["model"] != "hqc":
            continue
        p = rec["noise"]["single"]["p"] if rec["noise"]["single"] else 0.0
        circuit = build(qml, p)
        pr, head = rec["params"], rec["head"]
        params = [np.array(pr["lambda"]), np.array(pr["phi"]), np.array(pr["theta"]), np.array(head["W"]), np.array(head["b"])]
        for smp in rec["samples"]:
            s = np.array(smp["state"]) / np.array(rec["state_bounds"])
            e = np.array(circuit(*params[:3], s))
            o = outputs(np, circuit, params, s)
            assert np.max(np.abs(e - np.array(smp["expectations"]))) < 1e-10, (rec["name"], e, smp["expectations"])
            assert np.max(np.abs(o - np.array(smp["outputs"]))) < 1e-10, rec["name"]
        print(f"checked {rec['name']}: {len(rec['samples'])} states agree with cirq to 1e-10", file=sys.stderr)


def softmax(np, z):
    e = np.exp(z - np.max(z, axis=-1, keepdims=True))
    return e / np.sum(e, axis=-1, keepdims=True)


def iteration(qml, np, onp, circuit, params, adam, states, rng):
    # The episode: one policy evaluation per step, as an agent acting.
    actions, logp, values = [], [], []
    for s in states:
        o = onp.asarray(outputs(np, circuit, params, s))
        pi = onp.asarray(softmax(onp, o[:2]))
        a = int(rng.random() < pi[1])
        actions.append(a)
        logp.append(onp.log(pi[a]))
        values.append(o[2])
    rewards = onp.ones(STEPS)
    ret, g = onp.zeros(STEPS), 0.0
    for t in reversed(range(STEPS)):
        g = rewards[t] + GAMMA * g
        ret[t] = g
    ret = (ret - ret.mean()) / (ret.std() + 1e-8)
    adv = ret - onp.array(values)
    actions, logp = onp.array(actions), onp.array(logp)
    batch = onp.array(states)

    def loss(*ps):
        o = outputs(np, circuit, ps, batch)
        z = o[:, :2]
        lp = z - np.log(np.sum(np.exp(z), axis=1, keepdims=True))
        lp_a = lp[onp.arange(STEPS), actions]
        ratio = np.exp(lp_a - logp)
        surrogate = np.minimum(ratio * adv, np.clip(ratio, 1 - CLIP, 1 + CLIP) * adv)
        return -np.mean(surrogate) + CRITIC * np.mean((o[:, 2] - ret) ** 2)

    grad = qml.grad(loss, argnums=list(range(5)))
    for _ in range(EPOCHS):
        gs = [onp.asarray(x) for x in grad(*params)]
        norm = onp.sqrt(sum(float((x**2).sum()) for x in gs))
        if norm > CLIP_NORM:
            gs = [x * (CLIP_NORM / norm) for x in gs]
        params = adam(params, gs)
    return params


def make_adam(onp):
    state = {"t": 0, "m": None, "v": None}

    def step(params, grads):
        if state["m"] is None:
            state["m"] = [onp.zeros_like(g) for g in grads]
            state["v"] = [onp.zeros_like(g) for g in grads]
        state["t"] += 1
        t, out = state["t"], []
        for i, (p, g) in enumerate(zip(params, grads)):
            state["m"][i] = 0.9 * state["m"][i] + 0.1 * g
            state["v"][i] = 0.999 * state["v"][i] + 0.001 * g * g
            mh, vh = state["m"][i] / (1 - 0.9**t), state["v"][i] / (1 - 0.999**t)
            out.append(p - LR * mh / (onp.sqrt(vh) + 1e-7))
        return out

    return step


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--noise", type=float, default=0.003)
    ap.add_argument("--threads", type=int, default=None, help="pin BLAS/OpenMP to this many threads")
    args = ap.parse_args()
    if args.threads:
        for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[v] = str(args.threads)
    import cirq
    import numpy as onp
    import pennylane as qml
    from pennylane import numpy as np

    check_moments(cirq)
    check_golden(qml, np)
    rng = onp.random.default_rng(2)
    states = [rng.uniform(-1, 1, N) for _ in range(STEPS)]
    for noise in (0.0, args.noise):
        circuit = build(qml, noise)
        init = onp.random.default_rng(3)
        params = [
            np.ones((LAYERS, N), requires_grad=True),
            np.array(init.uniform(0, onp.pi, (LAYERS, len(PAIRS))), requires_grad=True),
            np.array(init.uniform(0, onp.pi, (LAYERS, N, 3)), requires_grad=True),
            np.array(init.uniform(-0.8, 0.8, (3, N)), requires_grad=True),
            np.zeros(3, requires_grad=True),
        ]
        adam = make_adam(onp)
        runs = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            params = [np.array(p, requires_grad=True) for p in iteration(qml, np, onp, circuit, params, adam, states, rng)]
            runs.append(time.perf_counter() - t0)
        out = {
            "peer": f"pennylane {qml.__version__} default.mixed (autograd backprop)",
            "workload": "ppo_episode100_hqc",
            "noise": noise,
            "median_s": statistics.median(runs),
            "runs": runs,
        }
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
