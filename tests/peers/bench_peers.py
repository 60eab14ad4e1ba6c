#!/usr/bin/env python3
"""Times the field's simulators on decohere's benchmark workload (see circuit.py).

Peers (each skipped, with a note, when its package is not installed):

  cirq-density_matrix                cirq.DensityMatrixSimulator (complex128), forward only
  cirq-statevector                   cirq.Simulator (complex128), noiseless forward only
  qiskit-aer-density_matrix          AerSimulator(method="density_matrix"), forward only;
                                     also the batch of 16 bound in one run()
  qiskit-aer-statevector             AerSimulator(method="statevector"), noiseless forward only
  pennylane-default.mixed-backprop   default.mixed, diff_method="backprop", autograd
  pennylane-lightning.qubit-adjoint  lightning.qubit, diff_method="adjoint", noiseless
  tfq-noisy-100traj-paramshift       tfq.layers.NoisyControlledPQC, 100 trajectories,
                                     ParameterShift gradients through tf.GradientTape
  tfq-noiseless-adjoint              tfq.layers.ControlledPQC, Adjoint gradients
  tensorcircuit-jax-density-backprop-f64 / -f32
                                     tc.DMCircuit under jax.jit (vmap for batches, value_and_grad:
                                     backpropagation through the density matrix), float64 / float32;
                                     compile_* rows: each function's first call (trace + compile + run);
                                     cost_curve_* rows: the noisy forward for 2..--tc-curve-max qubits
  tensorcircuit-jax-statevector-backprop-f64 / -f32
                                     tc.Circuit, noiseless, the same
  qulacs-density_matrix              ParametricQuantumCircuit on a DensityMatrix, forward only
  qulacs-statevector                 the same on a QuantumState; gradients by its backprop, noiseless

Workloads (milliseconds, median over >= 5 repetitions after one warm-up call):

  forward_p0.003                 expectations of Z0Z1 and Z2Z3 for one input, depolarize(0.003)
  forward_batch16_p0.003         the same for all 16 inputs in one call (Qiskit: one run())
  forward_gradient_p0.003        one input: forward + gradient of Z0Z1 - 0.5 Z2Z3 w.r.t. all 92 parameters
  dqn_update_batch16_p0.003      16 target forwards (s') + 16 forwards with gradients of the
                                 DQN loss mean((Q(s, a) - y)^2) w.r.t. all 92 parameters
  forward_noiseless, forward_batch16_noiseless, forward_gradient_noiseless,
  dqn_update_batch16_noiseless   the same without noise

decohere's own expectations on the same 16 inputs (the `decohere` group, with --decohere BINARY:
a checkpoint holding the workload's parameters, `decohere q-values` per input) are checked against the
same reference within 1e-10, with and without noise; decohere is timed by `decohere bench`, not here.

Before timing a peer, its expectation values on all 16 inputs are checked
against Cirq's DensityMatrixSimulator in complex128 (itself cross-checked
against an independent numpy simulation): within 1e-6 for exact simulators,
within 5/sqrt(R) for a trajectory estimator with R trajectories. Gradients of
exact peers are checked too, as a directional derivative against a central
difference of the Cirq reference. A peer that fails a check is not timed
(unless --time-anyway) and the script exits with status 1.

stdout: one JSON object per line, {"peer", "workload", "unit": "ms", "value", "reps"}.
stderr: versions, checks, skipped peers.

Usage:
    python bench_peers.py                       # every installed peer
    python bench_peers.py --peers pennylane,qiskit
    TF_USE_LEGACY_KERAS=1 python bench_peers.py --peers tfq
    python bench_peers.py --quick               # fewer repetitions, no gradient checks
    python bench_peers.py --threads 1           # every peer on one thread
    python bench_peers.py --peers tensorcircuit # in the TensorCircuit venv (requirements-tensorcircuit.txt)

Timing is wall clock: run nothing else meanwhile. The load average at start and end is logged;
with other work on the machine, OpenMP-threaded peers (Lightning above all) slow down by far
more than the others, so --threads 1 gives steadier figures there.
"""

import argparse
import importlib.util
import json
import os
import platform
import statistics
import sys
import time


def _early_threads():
    """--threads must act before numpy, Lightning or Aer load their thread pools."""
    for i, a in enumerate(sys.argv):
        if a == "--threads" and i + 1 < len(sys.argv):
            return sys.argv[i + 1]
        if a.startswith("--threads="):
            return a.split("=", 1)[1]
    return None


if _early_threads():
    for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TF_NUM_INTRAOP_THREADS", "TF_NUM_INTEROP_THREADS"):
        os.environ[_v] = _early_threads()
    # JAX (TensorCircuit): XLA's CPU thread pool, read when jax first creates its CPU client.
    _n = _early_threads()
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "")
        + f" --xla_cpu_multi_thread_eigen={'false' if _n == '1' else 'true'} intra_op_parallelism_threads={_n}"
    ).strip()

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import circuit as C  # noqa: E402

P = C.P_NOISE
W_OBS = np.array([1.0, -0.5])  # forward_gradient differentiates W_OBS . <O>, like `decohere bench`
TOL_EXACT = 1e-6
# decohere's f64 engines against Cirq's complex128 reference, as its golden tests (tests/golden/) hold them.
TOL_DECOHERE = 1e-10
TFQ_TRAJECTORIES = 100
TFQ_CHECK_TRAJECTORIES = 10000  # a second, tighter check of the trajectory estimator
FD_STEP = 1e-4

GROUPS = ("decohere", "cirq", "qiskit", "pennylane", "qulacs", "tensorcircuit", "tfq")
# The Python module each group needs (decohere needs Cirq for the reference, and --decohere).
MODULES = {
    "decohere": "cirq",
    "cirq": "cirq",
    "qiskit": "qiskit_aer",
    "pennylane": "pennylane",
    "qulacs": "qulacs",
    "tensorcircuit": "tensorcircuit",
    "tfq": "tensorflow_quantum",
}


def log(msg=""):
    print(msg, file=sys.stderr, flush=True)


def emit(peer, workload, value_ms, reps):
    row = {"peer": peer, "workload": workload, "unit": "ms", "value": round(value_ms, 6), "reps": reps}
    print(json.dumps(row), flush=True)
    log(f"  {peer:36} {workload:32} {value_ms:12.3f} ms  (median of {reps})")


class Bench:
    def __init__(self, args):
        self.args = args
        self.w = C.workload()
        self.failed = []
        self._ref = {}
        self.rng = np.random.default_rng(7)
        v = self.rng.standard_normal(C.N_SYMBOLS)
        self.direction = v / np.linalg.norm(v)  # for the directional-derivative checks

    # -- reference ---------------------------------------------------------

    def ref(self, p):
        """Cirq's expectations for the 16 inputs, shape (16, 2)."""
        if p not in self._ref:
            t = time.perf_counter()
            r = C.cirq_reference(self.w.theta, self.w.lmbd, self.w.inputs, p)
            n = C.numpy_reference(self.w.theta, self.w.lmbd, self.w.inputs, p)
            d = np.max(np.abs(r - n))
            assert d < 1e-10, f"Cirq reference disagrees with the numpy simulation: {d:.2e}"
            log(
                f"reference p={p}: Cirq DensityMatrixSimulator complex128 on 16 inputs "
                f"({time.perf_counter() - t:.1f} s); independent numpy simulation agrees within {d:.1e}"
            )
            self._ref[p] = r
        return self._ref[p]

    def central_difference(self, f):
        """d/dh f(theta + h v_theta, lambda + h v_lambda) at h = 0 along the check direction v, by a central
        difference (step FD_STEP); f evaluates the reference."""
        w, v = self.w, self.direction
        vt, vl = v[: C.N_THETA], v[C.N_THETA :]
        return (f(w.theta + FD_STEP * vt, w.lmbd + FD_STEP * vl) - f(w.theta - FD_STEP * vt, w.lmbd - FD_STEP * vl)) / (
            2 * FD_STEP
        )

    def ref_directional(self, p):
        """The directional derivative of W_OBS . <O> for input 0."""
        key = ("dir", p)
        if key not in self._ref:
            s0 = self.w.inputs[:1]
            self._ref[key] = self.central_difference(lambda t, l: float(W_OBS @ C.cirq_reference(t, l, s0, p)[0]))
        return self._ref[key]

    def ref_update_directional(self, p):
        """The directional derivative of the DQN loss mean_i (Q(s_i, a_i) - y_i)^2, y from the reference at the
        unperturbed parameters (the target network)."""
        key = ("update", p)
        if key not in self._ref:
            w = self.w
            y = C.dqn_targets(C.cirq_reference(w.theta, w.lmbd, w.next_inputs, p), w.rewards, w.dones)
            rows = np.arange(C.BATCH)

            def loss(t, l):
                return float(np.mean((C.cirq_reference(t, l, w.inputs, p)[rows, w.actions] - y) ** 2))

            self._ref[key] = self.central_difference(loss)
        return self._ref[key]

    # -- checks ------------------------------------------------------------

    def check(self, peer, got, p, tol, what="expectations"):
        got = np.asarray(got, dtype=float).reshape(C.BATCH, len(C.OBSERVABLES))
        d = float(np.max(np.abs(got - self.ref(p))))
        ok = d <= tol
        log(
            f"check {peer}: {what} p={p} vs Cirq, 16 inputs x {'/'.join(C.OBSERVABLE_NAMES)}: "
            f"max |diff| = {d:.2e} (tolerance {tol:.1e}) {'PASS' if ok else 'FAIL'}"
        )
        if not ok:
            self.failed.append(f"{peer} {what}")
        return ok

    def check_directional(self, peer, what, g_theta, g_lmbd, want, tol):
        """A peer's gradient (theta and lambda parts) along the check direction against `want()`, the
        reference's central difference (not computed under --quick)."""
        if self.args.quick:
            log(f"check {peer}: {what} not checked (--quick)")
            return True
        got = float(np.concatenate([np.ravel(g_theta), np.ravel(g_lmbd)]).astype(float) @ self.direction)
        want = want()
        d = abs(got - want)
        ok = d <= tol
        log(
            f"check {peer}: {what}, directional derivative along a random unit vector over all 92 parameters: "
            f"{got:.9f} vs Cirq central difference {want:.9f}: |diff| = {d:.1e} (tolerance {tol:.0e}) "
            f"{'PASS' if ok else 'FAIL'}"
        )
        if not ok:
            self.failed.append(f"{peer} {what.split(' p=')[0]}")
        return ok

    def check_gradient(self, peer, g_theta, g_lmbd, p, tol=TOL_EXACT):
        """The gradient of W_OBS . <O> for input 0."""
        return self.check_directional(peer, f"gradient p={p}", g_theta, g_lmbd, lambda: self.ref_directional(p), tol)

    def check_update_gradient(self, peer, g_theta, g_lmbd, p, tol=TOL_EXACT):
        """The DQN update's gradient against a central difference of the reference loss (every other peer's
        update is built from its checked forward and gradient)."""
        what = f"DQN-update gradient p={p}"
        return self.check_directional(peer, what, g_theta, g_lmbd, lambda: self.ref_update_directional(p), tol)

    def go(self, ok):
        if ok:
            return True
        if self.args.time_anyway:
            log("  (check failed; timing anyway because of --time-anyway)")
            return True
        log("  (check failed: not timed)")
        return False

    # -- timing ------------------------------------------------------------

    def time(self, peer, workload, f):
        a = self.args
        f()  # warm-up (tracing, compilation, caches)
        times = []
        start = time.perf_counter()
        while len(times) < a.reps or (time.perf_counter() - start < a.budget and len(times) < a.max_reps):
            t = time.perf_counter()
            f()
            times.append(time.perf_counter() - t)
        emit(peer, workload, statistics.median(times) * 1e3, len(times))

    def dqn_data(self):
        w = self.w
        return w.inputs, w.next_inputs, w.actions, w.rewards, w.dones


# ---------------------------------------------------------------------------
# decohere itself: checked like every peer (its timings come from `decohere bench`)


def decohere_checkpoint(binary, workdir, theta, lmbd):
    """A checkpoint of the tfq-tutorial VQC (this workload's circuit and observables) holding the
    workload's parameters: one training episode gives the file, then theta, lambda and w = 1 replace its
    parameters. decohere's theta is nested [layer][qubit][axis], its lambda [layer][qubit]: the
    layout of circuit.theta_index and circuit.input_index."""
    import subprocess

    out = os.path.join(workdir, "train")
    subprocess.run(
        [binary, "train", "--preset", "tfq-tutorial", "--episodes", "1", "--eval-episodes", "1",
         "--no-early-stop", "--quiet", "--out", out],
        check=True, stdout=subprocess.DEVNULL,
    )
    path = os.path.join(out, "checkpoint.json")
    with open(path) as f:
        ck = json.load(f)
    model = ck["model"]
    assert (model["qubits"], model["layers"], model["encoding"]) == (C.N_QUBITS, C.N_LAYERS, "tanh"), model
    assert model["observables"] == list(C.OBSERVABLE_NAMES), model["observables"]
    t = np.asarray(theta, dtype=float).reshape(C.N_LAYERS + 1, C.N_QUBITS, 3)
    assert all(t[l, q, a] == theta[C.theta_index(l, q, a)] for l in range(C.N_LAYERS + 1)
               for q in range(C.N_QUBITS) for a in range(3))
    ck["params"] = {
        "theta": t.tolist(),
        "lambda": np.asarray(lmbd, dtype=float).reshape(C.N_LAYERS, C.N_QUBITS).tolist(),
        "w": [1.0] * len(C.OBSERVABLES),
    }
    with open(path, "w") as f:
        json.dump(ck, f)  # Python's float repr round-trips: the parameters arrive bit for bit
    return path


def run_decohere(b):
    import subprocess
    import tempfile

    binary = b.args.decohere
    version = subprocess.run([binary, "--version"], check=True, capture_output=True, text=True).stdout.strip()
    log(f"{version} ({binary})")
    with tempfile.TemporaryDirectory() as workdir:
        path = decohere_checkpoint(binary, workdir, b.w.theta, b.w.lmbd)
        for p, peer in ((P, "decohere-exact-density"), (0, "decohere-exact-statevector")):
            got = []
            for s in b.w.inputs:
                obs = ",".join(repr(float(x)) for x in s)
                r = subprocess.run(
                    [binary, "q-values", "--checkpoint", path, "--obs", obs, "--noise", repr(p)],
                    check=True, capture_output=True, text=True,
                )
                got.append(json.loads(r.stdout)["expectations"])
            b.check(peer, got, p, TOL_DECOHERE)


# ---------------------------------------------------------------------------
# Cirq


def run_cirq(b):
    import cirq

    log(f"cirq-core {cirq.__version__}")
    syms = C.cirq_symbols()
    vals = C.symbol_values(b.w.theta, b.w.lmbd, b.w.inputs)

    def make(sim, p):
        circuit, qubits = C.cirq_circuit(p)
        obs = C.cirq_observables(qubits)

        def fwd(v):
            r = cirq.ParamResolver({s: float(x) for s, x in zip(syms, v)})
            return np.real(sim.simulate_expectation_values(circuit, obs, r, qubit_order=qubits))

        return fwd

    peer = "cirq-density_matrix"
    fwd = make(cirq.DensityMatrixSimulator(dtype=np.complex128), P)
    if b.go(b.check(peer, [fwd(v) for v in vals], P, TOL_EXACT)):
        b.time(peer, f"forward_p{P}", lambda: fwd(vals[0]))

    peer = "cirq-statevector"
    fwd0 = make(cirq.Simulator(dtype=np.complex128), None)
    if b.go(b.check(peer, [fwd0(v) for v in vals], 0, TOL_EXACT)):
        b.time(peer, "forward_noiseless", lambda: fwd0(vals[0]))


# ---------------------------------------------------------------------------
# Qiskit Aer


def run_qiskit(b):
    import qiskit
    import qiskit_aer
    from qiskit import QuantumCircuit
    from qiskit.circuit import ParameterVector
    from qiskit.quantum_info import SparsePauliOp
    from qiskit_aer import AerSimulator
    from qiskit_aer.noise import depolarizing_error

    log(f"qiskit {qiskit.__version__}, qiskit-aer {qiskit_aer.__version__}")

    def build(p):
        a = ParameterVector("a", C.N_SYMBOLS)
        qc = QuantumCircuit(C.N_QUBITS)
        # Qiskit's depolarizing_error(lam) is (1 - lam) rho + lam I/2 = Cirq's depolarize(p) for lam = 4p/3.
        err = depolarizing_error(4 * p / 3, 1) if p else None
        for m in C.moments():
            for gate, qs, k in m:
                if gate == "cz":
                    qc.cz(qs[0], qs[1])
                else:
                    getattr(qc, gate)(a[k], qs[0])
            if err is not None:  # after every moment, on every qubit (idle ones too)
                for q in range(C.N_QUBITS):
                    qc.append(err.to_instruction(), [q])
        for (x, y), name in zip(C.OBSERVABLES, C.OBSERVABLE_NAMES):
            op = SparsePauliOp.from_sparse_list([("ZZ", [x, y], 1.0)], C.N_QUBITS)
            qc.save_expectation_value(op, list(range(C.N_QUBITS)), label=name)
        return qc, a

    vals = C.symbol_values(b.w.theta, b.w.lmbd, b.w.inputs)

    def make(method, p):
        qc, a = build(p)
        opts = {"max_parallel_threads": b.args.threads} if b.args.threads else {}
        sim = AerSimulator(method=method, **opts)

        def fwd(v):  # v: (B, 92) -> (B, 2), all B bindings in one run()
            binds = [{a[k]: v[:, k].tolist() for k in range(C.N_SYMBOLS)}]
            res = sim.run(qc, parameter_binds=binds, shots=1).result()
            return np.array([[res.data(i)[n] for n in C.OBSERVABLE_NAMES] for i in range(len(v))])

        return fwd

    for method, p, tag in (("density_matrix", P, f"p{P}"), ("statevector", None, "noiseless")):
        peer = f"qiskit-aer-{method}"
        fwd = make(method, p)
        if b.go(b.check(peer, fwd(vals), p or 0, TOL_EXACT)):
            b.time(peer, f"forward_{tag}", lambda: fwd(vals[:1]))
            b.time(peer, f"forward_batch16_{tag}", lambda: fwd(vals))


# ---------------------------------------------------------------------------
# PennyLane


def run_pennylane(b):
    import pennylane as qml
    from pennylane import numpy as pnp

    from importlib import metadata

    try:
        lv = metadata.version("pennylane-lightning")
    except metadata.PackageNotFoundError:
        lv = "not installed"
    log(f"pennylane {qml.__version__}, pennylane-lightning {lv}")
    gates = {"rx": qml.RX, "ry": qml.RY, "rz": qml.RZ}
    ms = C.moments()

    def make(device, p, diff_method):
        dev = qml.device(device, wires=C.N_QUBITS)

        # interface "auto": plain numpy arguments run a bare forward; pennylane.numpy tensors
        # with requires_grad (under qml.grad) run autograd.
        @qml.qnode(dev, diff_method=diff_method)
        def qnode(theta, lmbd, s):
            enc = C.encoded_inputs(lmbd, s, xp=qml.math)  # (20,) or, broadcast, (B, 20)
            for m in ms:
                for gate, qs, k in m:
                    if gate == "cz":
                        qml.CZ(wires=list(qs))
                    else:
                        a = theta[k] if k < C.N_THETA else enc[..., k - C.N_THETA]
                        gates[gate](a, wires=qs[0])
                if p:  # after every moment, on every wire
                    for q in range(C.N_QUBITS):
                        qml.DepolarizingChannel(p, wires=q)
            return [qml.expval(qml.Z(x) @ qml.Z(y)) for x, y in C.OBSERVABLES]

        def q(theta, lmbd, s):
            return qml.math.stack(qnode(theta, lmbd, s))  # (2,) or (2, B)

        return q

    w = b.w
    theta = pnp.array(w.theta, requires_grad=True)
    lmbd = pnp.array(w.lmbd, requires_grad=True)
    theta_t, lmbd_t = np.array(w.theta), np.array(w.lmbd)  # target network: no gradient
    S, S2, A, R, D = b.dqn_data()
    idx = np.arange(C.BATCH)
    batch = b.args.pennylane_batch

    def peer_run(peer, device, p, diff_method, tag):
        try:
            q = make(device, p, diff_method)
        except Exception as e:  # noqa: BLE001
            log(f"skip {peer}: {type(e).__name__}: {e}")
            return
        got = np.array([q(w.theta, w.lmbd, s) for s in S])
        ok = b.check(peer, got, p or 0, TOL_EXACT)
        got_b = np.asarray(q(w.theta, w.lmbd, S)).T
        ok &= b.check(peer, got_b, p or 0, TOL_EXACT, what="broadcast expectations")

        def f_grad(s):
            return qml.grad(lambda th, lm: pnp.dot(W_OBS, q(th, lm, s)))(theta, lmbd)

        ok &= b.check_gradient(peer, *f_grad(S[0]), p or 0)
        if not b.go(ok):
            return

        def update_broadcast():
            y = C.dqn_targets(np.asarray(q(theta_t, lmbd_t, S2)).T, R, D)

            def loss(th, lm):
                qa = q(th, lm, S)[A, idx]
                return pnp.mean((qa - y) ** 2)

            return qml.grad(loss)(theta, lmbd)

        def update_loop():
            y = C.dqn_targets(np.array([q(theta_t, lmbd_t, s) for s in S2]), R, D)

            def loss(th, lm):
                tot = 0.0
                for i in range(C.BATCH):
                    tot = tot + (q(th, lm, S[i])[A[i]] - y[i]) ** 2
                return tot / C.BATCH

            return qml.grad(loss)(theta, lmbd)

        if not b.args.quick:
            gb, gl = update_broadcast(), update_loop()
            d = max(np.max(np.abs(np.asarray(x) - np.asarray(y))) for x, y in zip(gb, gl))
            log(f"check {peer}: DQN-update gradient, broadcast vs per-sample loop: max |diff| = {d:.1e}")
            if d > TOL_EXACT:
                b.failed.append(f"{peer} update gradient")
        b.time(peer, f"forward_{tag}", lambda: q(w.theta, w.lmbd, S[0]))
        b.time(peer, f"forward_batch16_{tag}", lambda: q(w.theta, w.lmbd, S))
        b.time(peer, f"forward_gradient_{tag}", lambda: f_grad(S[0]))
        for mode, fn in (("broadcast", update_broadcast), ("loop", update_loop)):
            if batch in (mode, "both"):
                name = peer if batch != "both" or mode == "broadcast" else f"{peer}-loop"
                b.time(name, f"dqn_update_batch16_{tag}", fn)

    peer_run("pennylane-default.mixed-backprop", "default.mixed", P, "backprop", f"p{P}")
    peer_run("pennylane-lightning.qubit-adjoint", "lightning.qubit", None, "adjoint", "noiseless")


# ---------------------------------------------------------------------------
# TensorFlow Quantum


def run_tfq(b):
    os.environ.setdefault("TF_USE_LEGACY_KERAS", "1")
    import cirq
    import tensorflow as tf

    if b.args.threads:  # before TFQ's import initialises the context (TF_NUM_*_THREADS are set too)
        tf.config.threading.set_intra_op_parallelism_threads(b.args.threads)
        tf.config.threading.set_inter_op_parallelism_threads(b.args.threads)
    import tensorflow_quantum as tfq

    log(f"tensorflow {tf.__version__}, tensorflow-quantum {tfq.__version__}, cirq-core {cirq.__version__}")
    w = b.w
    f32 = tf.float32
    S, S2, A, R, D = (tf.constant(x, dtype=f32) for x in b.dqn_data())
    A = tf.constant(b.w.actions, dtype=tf.int32)
    s0 = S[:1]
    W = tf.constant(W_OBS[None, :], dtype=f32)
    empty = tfq.convert_to_tensor([cirq.Circuit()])

    def make(layer):
        """The tutorial's ReUploadingPQC: symbol values = [theta, tanh(lambda * tiled inputs)]."""
        theta = tf.Variable(w.theta[None, :], dtype=f32)
        lmbd = tf.Variable(w.lmbd, dtype=f32)
        theta_t = tf.Variable(w.theta[None, :], dtype=f32)
        lmbd_t = tf.Variable(w.lmbd, dtype=f32)

        def model(s, th, lm):
            n = tf.shape(s)[0]
            enc = tf.tanh(lm * tf.tile(s, [1, C.N_LAYERS]))
            vals = tf.concat([tf.tile(th, [n, 1]), enc], axis=1)
            return layer([tf.tile(empty, [n]), vals])  # (n, 2)

        @tf.function
        def forward(s):
            return model(s, theta, lmbd)

        @tf.function
        def forward_grad(s):
            with tf.GradientTape() as tape:
                f = tf.reduce_sum(model(s, theta, lmbd) * W)
            return tape.gradient(f, [theta, lmbd])

        @tf.function
        def update(s, s2, a, r, d):
            y = r + C.GAMMA * tf.reduce_max(model(s2, theta_t, lmbd_t), axis=1) * (1.0 - d)
            with tf.GradientTape() as tape:
                qa = tf.gather(model(s, theta, lmbd), a, axis=1, batch_dims=1)
                loss = tf.reduce_mean(tf.square(qa - y))
            return tape.gradient(loss, [theta, lmbd])

        return forward, forward_grad, update

    def symbols_in_order(layer):
        names = getattr(layer, "_symbols_list", None) or getattr(layer, "_symbols", None)
        if names is None:
            return True
        names = [x.decode() if isinstance(x, bytes) else str(x) for x in np.array(names).ravel()]
        return names == [str(s) for s in C.cirq_symbols()]

    noisy, qubits = C.cirq_circuit(P)
    clean, _ = C.cirq_circuit(None)
    ops = C.cirq_observables(qubits)

    # Noisy: trajectories, parameter-shift gradients (the only noisy differentiator).
    peer = f"tfq-noisy-{TFQ_TRAJECTORIES}traj-paramshift"
    layer = tfq.layers.NoisyControlledPQC(
        noisy, ops, repetitions=TFQ_TRAJECTORIES, sample_based=False, differentiator=tfq.differentiators.ParameterShift()
    )
    if not symbols_in_order(layer):
        log(f"note {peer}: control symbols are not in index order; the check below decides")
    fwd, fgrad, upd = make(layer)
    ok = b.check(peer, fwd(S).numpy(), P, 5 / np.sqrt(TFQ_TRAJECTORIES), what=f"expectations ({TFQ_TRAJECTORIES} traj.)")
    if not b.args.quick:
        big = tfq.layers.NoisyControlledPQC(noisy, ops, repetitions=TFQ_CHECK_TRAJECTORIES, sample_based=False)
        ok &= b.check(
            peer,
            make(big)[0](S).numpy(),
            P,
            5 / np.sqrt(TFQ_CHECK_TRAJECTORIES),
            what=f"expectations ({TFQ_CHECK_TRAJECTORIES} traj.)",
        )
    log(f"check {peer}: gradient not checked against the reference (a {TFQ_TRAJECTORIES}-trajectory estimate)")
    if b.go(ok):
        b.time(peer, f"forward_p{P}", lambda: fwd(s0))
        b.time(peer, f"forward_batch16_p{P}", lambda: fwd(S))
        b.time(peer, f"forward_gradient_p{P}", lambda: fgrad(s0))
        b.time(peer, f"dqn_update_batch16_p{P}", lambda: upd(S, S2, A, R, D))

    # Noiseless: exact (single precision), adjoint gradients.
    peer = "tfq-noiseless-adjoint"
    layer = tfq.layers.ControlledPQC(clean, ops, differentiator=tfq.differentiators.Adjoint())
    fwd, fgrad, upd = make(layer)
    ok = b.check(peer, fwd(S).numpy(), 0, b.args.tol_f32, what="expectations (float32)")
    gt, gl = fgrad(s0)
    ok &= b.check_gradient(peer, gt.numpy(), gl.numpy(), 0, tol=b.args.tol_f32)
    if b.go(ok):
        b.time(peer, "forward_noiseless", lambda: fwd(s0))
        b.time(peer, "forward_batch16_noiseless", lambda: fwd(S))
        b.time(peer, "forward_gradient_noiseless", lambda: fgrad(s0))
        b.time(peer, "dqn_update_batch16_noiseless", lambda: upd(S, S2, A, R, D))


# ---------------------------------------------------------------------------
# TensorCircuit with JAX


def tc_model(tc, jnp, n, layers, p):
    """q(theta, lmbd, s) -> <Z_a Z_b> for the circuit of `circuit.moments(n, layers)` in TensorCircuit:
    a DMCircuit with depolarize(p) as three Pauli channels of p/3 after every moment on every qubit (Cirq's
    `with_noise`), or, for p = 0, a statevector Circuit. Differentiable and jit-able with the JAX backend."""
    ms = C.moments(n, layers)
    obs = C.OBSERVABLES if n == C.N_QUBITS else ((0, n - 1),)

    def q(theta, lmbd, s):
        enc = jnp.tanh(lmbd * jnp.concatenate([s] * layers, axis=-1))
        vals = jnp.concatenate([theta, enc])
        c = tc.DMCircuit(n) if p else tc.Circuit(n)
        for m in ms:
            for gate, qs, k in m:
                if gate == "cz":
                    c.cz(qs[0], qs[1])
                else:
                    getattr(c, gate)(qs[0], theta=vals[k])
            if p:
                for q_ in range(n):
                    c.depolarizing(q_, px=p / 3, py=p / 3, pz=p / 3)
        return jnp.stack([jnp.real(c.expectation_ps(z=[a, b])) for a, b in obs])

    return q


def run_tensorcircuit(b):
    import jax

    jax.config.update("jax_enable_x64", True)  # float64 for the f64 rows; the f32 rows cast to float32
    import jax.numpy as jnp
    import tensorcircuit as tc

    tc.set_backend("jax")
    log(
        f"tensorcircuit {tc.__version__}, jax {jax.__version__}, jaxlib {jax.lib.__version__}, "
        f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}"
    )
    w = b.w
    S, S2, A, R, D = b.dqn_data()
    idx = np.arange(C.BATCH)

    def ready(x):
        return jax.block_until_ready(x)

    for prec, ctype, rdt in (("f64", "complex128", jnp.float64), ("f32", "complex64", jnp.float32)):
        tc.set_dtype(ctype)  # read when a function is traced: each precision traces its own functions
        tol = TOL_EXACT if prec == "f64" else b.args.tol_f32
        arr = lambda x: jnp.asarray(x, dtype=rdt)  # noqa: E731
        th, lm, Sj, S2j, Rj, Dj = map(arr, (w.theta, w.lmbd, S, S2, R, D))
        Aj = jnp.asarray(A)
        Wj = arr(W_OBS)
        for p, kind, tag in ((P, "density", f"p{P}"), (0, "statevector", "noiseless")):
            peer = f"tensorcircuit-jax-{kind}-backprop-{prec}"
            q = tc_model(tc, jnp, C.N_QUBITS, C.N_LAYERS, p)
            fwd = jax.jit(q)
            fwd_batch = jax.jit(jax.vmap(q, in_axes=(None, None, 0)))
            fgrad = jax.jit(jax.value_and_grad(lambda t, l, s: jnp.dot(Wj, q(t, l, s)), argnums=(0, 1)))

            @jax.jit
            def update(t, l, tt, lt, s, s2, a, r, d):
                # Target network: the same parameters, held fixed (as in the other peers' updates).
                y = jax.lax.stop_gradient(r + C.GAMMA * jnp.max(jax.vmap(q, in_axes=(None, None, 0))(tt, lt, s2), axis=1) * (1.0 - d))

                def loss(t, l):
                    qa = jax.vmap(q, in_axes=(None, None, 0))(t, l, s)[idx, a]
                    return jnp.mean((qa - y) ** 2)

                return jax.value_and_grad(loss, argnums=(0, 1))(t, l)

            # The first call of each function traces and compiles it (once per shape, precision, noise level).
            calls = {
                f"forward_{tag}": lambda: ready(fwd(th, lm, Sj[0])),
                f"forward_batch16_{tag}": lambda: ready(fwd_batch(th, lm, Sj)),
                f"forward_gradient_{tag}": lambda: ready(fgrad(th, lm, Sj[0])),
                f"dqn_update_batch16_{tag}": lambda: ready(update(th, lm, th, lm, Sj, S2j, Aj, Rj, Dj)),
            }
            compile_ms = {}
            first = {}
            for name, f in calls.items():
                t = time.perf_counter()
                first[name] = f()
                compile_ms[name] = (time.perf_counter() - t) * 1e3
            log(f"{peer}: first calls (trace + compile + run): " + ", ".join(f"{k} {v / 1e3:.1f} s" for k, v in compile_ms.items()))
            ok = b.check(peer, np.asarray(first[f"forward_batch16_{tag}"]), p, tol, what=f"vmapped expectations ({prec})")
            ok &= b.check(peer, np.array([np.asarray(fwd(th, lm, s)) for s in Sj]), p, tol, what=f"expectations ({prec})")
            _, (gt, gl) = first[f"forward_gradient_{tag}"]
            ok &= b.check_gradient(peer, np.asarray(gt), np.asarray(gl), p, tol=tol)
            _, (ut, ul) = first[f"dqn_update_batch16_{tag}"]
            ok &= b.check_update_gradient(peer, np.asarray(ut), np.asarray(ul), p, tol=tol)
            if not b.go(ok):
                continue
            for name, f in calls.items():
                b.time(peer, name, f)
                emit(peer, f"compile_{name}", compile_ms[name], 1)

    if b.args.quick:
        log("tensorcircuit cost curve: skipped (--quick)")
        return
    # The cost curve: one noisy forward (5 layers, f64) against qubit count, as `decohere bench` times its
    # engines, with random parameters (the timing does not depend on them). The peer evaluates one observable,
    # Z0 Z_{n-1}, where decohere's curve evaluates two (Z0 and Z_{n-1}): if anything it times the peer on less.
    tc.set_dtype("complex128")
    peer = "tensorcircuit-jax-density-backprop-f64"
    rng = np.random.default_rng(1)
    for n in range(2, b.args.tc_curve_max + 1):
        q = jax.jit(tc_model(tc, jnp, n, C.N_LAYERS, P))
        t = jnp.asarray(rng.uniform(0, 3, 3 * n * (C.N_LAYERS + 1)))
        l = jnp.asarray(rng.uniform(0, 3, n * C.N_LAYERS))
        s = jnp.asarray(rng.uniform(-1, 1, n))
        t0 = time.perf_counter()
        ready(q(t, l, s))
        emit(peer, f"compile_cost_curve_forward_density_{n}q", (time.perf_counter() - t0) * 1e3, 1)
        b.time(peer, f"cost_curve_forward_density_{n}q", lambda: ready(q(t, l, s)))


# ---------------------------------------------------------------------------
# Qulacs


def run_qulacs(b):
    from importlib import metadata

    from qulacs import DensityMatrix, Observable, ParametricQuantumCircuit, QuantumState
    from qulacs.gate import CZ, DepolarizingNoise, ParametricRX, ParametricRY, ParametricRZ

    log(f"qulacs {metadata.version('qulacs')}")
    gates = {"rx": ParametricRX, "ry": ParametricRY, "rz": ParametricRZ}
    w = b.w
    S, S2, A, R, D = b.dqn_data()

    def observable(coeffs):
        o = Observable(C.N_QUBITS)
        for c, (x, y) in zip(coeffs, C.OBSERVABLES):
            o.add_operator(float(c), f"Z {x} Z {y}")
        return o

    obs = [observable(np.eye(len(C.OBSERVABLES))[i]) for i in range(len(C.OBSERVABLES))]

    def build(p):
        """A ParametricQuantumCircuit; `order[i]` is the symbol of parametric gate i. Qulacs' rotations are
        exp(+i a P / 2), the opposite sign of Cirq's, so each angle goes in negated. DepolarizingNoise(q, p)
        applies X, Y, Z with probability p/3 each: on a DensityMatrix, exactly Cirq's depolarize(p)."""
        c = ParametricQuantumCircuit(C.N_QUBITS)
        order = []
        for m in C.moments():
            for gate, qs, k in m:
                if gate == "cz":
                    c.add_gate(CZ(qs[0], qs[1]))
                else:
                    c.add_parametric_gate(gates[gate](qs[0], 0.0))
                    order.append(k)
            if p:
                for q in range(C.N_QUBITS):
                    c.add_gate(DepolarizingNoise(q, p))
        return c, order

    def make(p):
        c, order = build(p)
        state = DensityMatrix(C.N_QUBITS) if p else QuantumState(C.N_QUBITS)

        def bind(theta, lmbd, s):
            vals = C.symbol_values(theta, lmbd, s)
            for i, k in enumerate(order):
                c.set_parameter(i, -vals[k])

        def fwd(theta, lmbd, s):
            bind(theta, lmbd, s)
            state.set_zero_state()
            c.update_quantum_state(state)
            return np.array([o.get_expectation_value(state) for o in obs])

        def grad(theta, lmbd, s, coeffs):
            """Gradient of coeffs . <O> w.r.t. (theta, lambda), noiseless: Qulacs' backprop gives d/d(angle
            fed in); the chain rule through the negation and x = tanh(lambda s) gives the parameters'."""
            bind(theta, lmbd, s)
            g_angle = -np.asarray(c.backprop(observable(coeffs)))
            g = np.zeros(C.N_SYMBOLS)
            np.add.at(g, order, g_angle)
            tiled = np.concatenate([s] * C.N_LAYERS)
            sech2 = 1.0 - np.tanh(lmbd * tiled) ** 2
            return g[: C.N_THETA], g[C.N_THETA :] * tiled * sech2

        return fwd, grad

    for p, kind, tag in ((P, "density_matrix", f"p{P}"), (0, "statevector", "noiseless")):
        peer = f"qulacs-{kind}"
        fwd, grad = make(p)
        ok = b.check(peer, [fwd(w.theta, w.lmbd, s) for s in S], p, TOL_EXACT)
        if not p:
            ok &= b.check_gradient(peer, *grad(w.theta, w.lmbd, S[0], W_OBS), 0)

        def update():
            y = C.dqn_targets(np.array([fwd(w.theta, w.lmbd, s) for s in S2]), R, D)
            gt, gl = np.zeros(C.N_THETA), np.zeros(C.N_LAMBDA)
            for i in range(C.BATCH):
                qa = fwd(w.theta, w.lmbd, S[i])[A[i]]
                coeffs = np.zeros(len(C.OBSERVABLES))
                coeffs[A[i]] = 2.0 * (qa - y[i]) / C.BATCH
                dt, dl = grad(w.theta, w.lmbd, S[i], coeffs)
                gt += dt
                gl += dl
            return gt, gl

        if not p:
            ok &= b.check_update_gradient(peer, *update(), 0)
        if not b.go(ok):
            continue
        b.time(peer, f"forward_{tag}", lambda: fwd(w.theta, w.lmbd, S[0]))
        b.time(peer, f"forward_batch16_{tag}", lambda: [fwd(w.theta, w.lmbd, s) for s in S])
        if not p:  # Qulacs' backprop is for pure states only
            b.time(peer, f"forward_gradient_{tag}", lambda: grad(w.theta, w.lmbd, S[0], W_OBS))
            b.time(peer, f"dqn_update_batch16_{tag}", update)


RUNNERS = {
    "decohere": run_decohere,
    "cirq": run_cirq,
    "qiskit": run_qiskit,
    "pennylane": run_pennylane,
    "tfq": run_tfq,
    "tensorcircuit": run_tensorcircuit,
    "qulacs": run_qulacs,
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peers", default=",".join(GROUPS), help=f"comma-separated subset of {','.join(GROUPS)}")
    ap.add_argument("--reps", type=int, default=5, help="minimum repetitions per workload (default 5)")
    ap.add_argument("--budget", type=float, default=3.0, help="seconds per workload before stopping at --reps")
    ap.add_argument("--max-reps", type=int, default=200)
    ap.add_argument("--quick", action="store_true", help="--reps 5 --budget 0.5, no gradient checks")
    ap.add_argument(
        "--pennylane-batch",
        choices=("broadcast", "loop", "both"),
        default="broadcast",
        help="DQN update in PennyLane: the 16 samples as one broadcast tape, a per-sample loop, or both",
    )
    ap.add_argument(
        "--tol-f32",
        type=float,
        default=1e-5,
        help="tolerance for single-precision exact peers (TensorFlow Quantum's qsim is float32)",
    )
    ap.add_argument(
        "--threads",
        type=int,
        help="limit every peer to N threads (OMP/OpenBLAS/MKL_NUM_THREADS, TensorFlow's thread pools, "
        "Aer's max_parallel_threads); default: each peer's own default",
    )
    ap.add_argument(
        "--tc-curve-max",
        type=int,
        default=8,
        help="TensorCircuit's cost curve times its noisy forward for 2..N qubits (default 8)",
    )
    ap.add_argument("--time-anyway", action="store_true", help="time peers whose check failed")
    ap.add_argument(
        "--decohere",
        metavar="BINARY",
        help="the decohere binary whose expectations the 'decohere' group checks against Cirq "
        "(compare.sh passes target/release/decohere); without it that group is skipped",
    )
    args = ap.parse_args()
    if args.quick:
        args.budget = min(args.budget, 0.5)
    wanted = [p.strip() for p in args.peers.split(",") if p.strip()]
    bad = [p for p in wanted if p not in GROUPS]
    if bad:
        ap.error(f"unknown peers {bad}; choose from {GROUPS}")

    log(
        f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs; workload: {C.N_QUBITS} qubits, {C.N_LAYERS} layers, {C.N_MOMENTS} moments, "
        f"depolarize({P}) after every moment on every qubit, batch {C.BATCH}; "
        f"threads: {args.threads or 'each peer default'}; load average {os.getloadavg()[0]:.2f}"
    )
    b = Bench(args)
    ran = 0
    for g in wanted:
        if g == "decohere" and not args.decohere:
            log("skip decohere: no --decohere BINARY given")
            continue
        if importlib.util.find_spec(MODULES[g]) is None:
            log(f"skip {g}: python module {MODULES[g]!r} is not installed in {sys.prefix}")
            continue
        log(f"--- {g}")
        try:
            RUNNERS[g](b)
            ran += 1
        except Exception as e:  # noqa: BLE001
            import traceback

            traceback.print_exc()
            log(f"FAIL {g}: {type(e).__name__}: {e}")
            b.failed.append(f"{g} ({type(e).__name__})")
    if b.failed:
        log(f"FAILED: {', '.join(b.failed)}")
        sys.exit(1)
    log(f"done: {ran} peer group(s), all checks passed; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
