#!/usr/bin/env python3
"""PennyLane (default.mixed) or TensorCircuit-JAX doing what `cargo bench -p decohere-core --bench training --
ppo_episode` times:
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
loss weight 0.9, no entropy, Adam lr 0.005 with gradient-norm clipping 0.5.

--peer pennylane: gradients by PennyLane's backpropagation through default.mixed with autograd, the 100 steps
of a loss as one broadcast execution. --peer tensorcircuit: a tc.DMCircuit (noiseless: tc.Circuit) in float64,
the step's forward and the loss's gradient (jax.vmap over the 100 steps, jax.grad) each under jax.jit; the first
iteration traces and compiles both, and is reported apart ("compile_s") from the timed ones.

    tests/peers/.venv/bin/python tests/peers/ppo_hqc.py [--repeats 3] [--noise 0.003] [--threads 1]
    tests/peers/.venv-tc/bin/python tests/peers/ppo_hqc.py --peer tensorcircuit --threads 1

Prints one JSON line per setting: {"peer", "workload", "noise", "median_s", "runs"} (TensorCircuit adds
"compile_s"). Divide by the criterion medians of `ppo_episode100_hqc_{statevector_noiseless,density_p0.003}_f64`
for the ratio.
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


def build_tc(tc, jnp, noise):
    """The same circuit in TensorCircuit for one state s of shape (4,): <Z_i>, shape (4,). cphase is
    diag(1, 1, 1, e^{i phi}), PennyLane's ControlledPhaseShift; depolarize(p) as Pauli channels of p/3."""

    def circuit(lam, phi, theta, s):
        c = tc.DMCircuit(N) if noise else tc.Circuit(N)

        def moment_noise():
            if noise:
                for q in range(N):
                    c.depolarizing(q, px=noise / 3, py=noise / 3, pz=noise / 3)

        for l in range(LAYERS):
            for q in range(N):
                c.rx(q, theta=lam[l, q] * s[q])
            moment_noise()
            for moment in PAIR_MOMENTS:
                for a, b in moment:
                    c.cphase(a, b, theta=phi[l, PAIRS.index((a, b))])
                moment_noise()
            for k, gate in enumerate(("rx", "ry", "rz")):
                for q in range(N):
                    getattr(c, gate)(q, theta=theta[l, q, k])
                moment_noise()
        return jnp.stack([jnp.real(c.expectation_ps(z=[q])) for q in range(N)])

    return circuit


def head(expectations, params):
    """Two policy logits and the value: W <Z> + b (the last axis of `expectations` is the qubit)."""
    w, b = params[3], params[4]
    return expectations @ w.T + b


def check_moments(cirq):
    qs = cirq.LineQubit.range(N)
    c = cirq.Circuit(cirq.CZPowGate(exponent=0.3).on(qs[a], qs[b]) for a, b in PAIRS)
    got = [sorted(tuple(qs.index(q) for q in op.qubits) for op in m.operations) for m in c]
    assert got == [sorted(m) for m in PAIR_MOMENTS], got


def check_golden(onp, expect_for):
    """expect_for(p) -> f(params, s): the four <Z_i> for one state; checked with the head against cirq."""
    for rec in json.loads(GOLDEN.read_text())["policies"]:
        if rec["model"] != "hqc":
            continue
        p = rec["noise"]["single"]["p"] if rec["noise"]["single"] else 0.0
        expect = expect_for(p)
        pr, hd = rec["params"], rec["head"]
        params = [onp.array(pr["lambda"]), onp.array(pr["phi"]), onp.array(pr["theta"]), onp.array(hd["W"]), onp.array(hd["b"])]
        for smp in rec["samples"]:
            s = onp.array(smp["state"]) / onp.array(rec["state_bounds"])
            e = onp.asarray(expect(params, s))
            o = head(e, params)
            assert onp.max(onp.abs(e - onp.array(smp["expectations"]))) < 1e-10, (rec["name"], e, smp["expectations"])
            assert onp.max(onp.abs(o - onp.array(smp["outputs"]))) < 1e-10, rec["name"]
        print(f"checked {rec['name']}: {len(rec['samples'])} states agree with cirq to 1e-10", file=sys.stderr)


def softmax(np, z):
    e = np.exp(z - np.max(z, axis=-1, keepdims=True))
    return e / np.sum(e, axis=-1, keepdims=True)


def ppo_loss(np, o, actions, logp, adv, ret):
    """The clipped surrogate plus the weighted value loss, from the outputs o (100, 3) of the episode's states."""
    z = o[:, :2]
    lp = z - np.log(np.sum(np.exp(z), axis=1, keepdims=True))
    lp_a = lp[np.arange(STEPS), actions]
    ratio = np.exp(lp_a - logp)
    surrogate = np.minimum(ratio * adv, np.clip(ratio, 1 - CLIP, 1 + CLIP) * adv)
    return -np.mean(surrogate) + CRITIC * np.mean((o[:, 2] - ret) ** 2)


def iteration(onp, act, grad_loss, params, adam, states, rng):
    """act(params, s) -> outputs (3,); grad_loss(params, batch, actions, logp, adv, ret) -> 5 gradients."""
    # The episode: one policy evaluation per step, as an agent acting.
    actions, logp, values = [], [], []
    for s in states:
        o = onp.asarray(act(params, s))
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
    for _ in range(EPOCHS):
        gs = [onp.asarray(x) for x in grad_loss(params, batch, actions, logp, adv, ret)]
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
            out.append(onp.asarray(p) - LR * mh / (onp.sqrt(vh) + 1e-7))
        return out

    return step


def pennylane_backend(onp):
    import pennylane as qml
    from pennylane import numpy as np

    def expect_for(p):
        circuit = build(qml, p)
        return lambda params, s: onp.asarray(circuit(*params[:3], s))

    def make(noise):
        circuit = build(qml, noise)

        def outputs(params, s):
            return head(np.stack(circuit(*params[:3], s), axis=-1), params)

        def act(params, s):
            return onp.asarray(outputs(params, s))

        def grad_loss(params, batch, actions, logp, adv, ret):
            ps = [np.array(p, requires_grad=True) for p in params]
            loss = lambda *ps: ppo_loss(np, outputs(ps, batch), actions, logp, adv, ret)  # noqa: E731
            return qml.grad(loss, argnums=list(range(5)))(*ps)

        return act, grad_loss

    return f"pennylane {qml.__version__} default.mixed (autograd backprop)", expect_for, make


def tensorcircuit_backend(onp):
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import tensorcircuit as tc

    tc.set_backend("jax")
    tc.set_dtype("complex128")

    def expect_for(p):
        return jax.jit(build_tc(tc, jnp, p))  # (lam, phi, theta, s): called with the params' first three

    def make(noise):
        circuit = build_tc(tc, jnp, noise)
        batched = jax.vmap(circuit, in_axes=(None, None, None, 0))

        @jax.jit
        def act(params, s):
            return head(circuit(*params[:3], s), params)

        @jax.jit
        def grad_loss(params, batch, actions, logp, adv, ret):
            loss = lambda ps: ppo_loss(jnp, head(batched(*ps[:3], batch), ps), actions, logp, adv, ret)  # noqa: E731
            return jax.grad(loss)(list(params))

        return act, grad_loss

    def expect_checked(p):
        f = expect_for(p)
        return lambda params, s: f(*params[:3], s)

    return f"tensorcircuit {tc.__version__} DMCircuit, jax {jax.__version__} (jit, backprop)", expect_checked, make


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--peer", choices=("pennylane", "tensorcircuit"), default="pennylane")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--noise", type=float, default=0.003)
    ap.add_argument("--threads", type=int, default=None, help="pin BLAS/OpenMP (and XLA's CPU pool) to this many threads")
    args = ap.parse_args()
    if args.threads:
        for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[v] = str(args.threads)
        eigen = "false" if args.threads == 1 else "true"
        os.environ["XLA_FLAGS"] = (
            os.environ.get("XLA_FLAGS", "") + f" --xla_cpu_multi_thread_eigen={eigen} intra_op_parallelism_threads={args.threads}"
        ).strip()
    import cirq
    import numpy as onp

    name, expect_for, make = (pennylane_backend if args.peer == "pennylane" else tensorcircuit_backend)(onp)
    check_moments(cirq)
    check_golden(onp, expect_for)
    rng = onp.random.default_rng(2)
    states = [rng.uniform(-1, 1, N) for _ in range(STEPS)]
    for noise in (0.0, args.noise):
        act, grad_loss = make(noise)
        init = onp.random.default_rng(3)
        params = [
            onp.ones((LAYERS, N)),
            init.uniform(0, onp.pi, (LAYERS, len(PAIRS))),
            init.uniform(0, onp.pi, (LAYERS, N, 3)),
            init.uniform(-0.8, 0.8, (3, N)),
            onp.zeros(3),
        ]
        adam = make_adam(onp)
        out = {"peer": name, "workload": "ppo_episode100_hqc", "noise": noise}
        if args.peer == "tensorcircuit":  # the first iteration traces and compiles act and grad_loss
            t0 = time.perf_counter()
            params = iteration(onp, act, grad_loss, params, adam, states, rng)
            out["compile_s"] = time.perf_counter() - t0
        runs = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            params = iteration(onp, act, grad_loss, params, adam, states, rng)
            runs.append(time.perf_counter() - t0)
        out.update(median_s=statistics.median(runs), runs=runs)
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
