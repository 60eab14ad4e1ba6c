"""The simulator API: shapes, dtypes, agreement with the agents' Rust calls, gradients against finite
differences, and one-line refusals of bad arrays."""

import numpy as np
import pytest

import decohere


def vqc(**kw):
    return decohere.VQC(4, layers=3, observables=["Z0Z1", "Z2Z3"], **kw)


def assert_vjp_matches_central_differences(m, p, x, dout, indices, h=1e-6):
    """The VJP's entries at `indices` against central differences of `sum(dout * forward)`."""
    g = m.vjp(p, x, dout)
    for k in indices:
        e = np.zeros_like(p)
        e[k] = h
        fd = (np.sum(dout * m.forward(p + e, x)) - np.sum(dout * m.forward(p - e, x))) / (2 * h)
        assert abs(fd - g[k]) < 1e-7 * max(1.0, abs(fd)), (k, fd, g[k])


def test_shapes_and_batches_equal_single_rows():
    m = vqc(noise=0.003)
    p = m.init_params(1)
    assert p.shape == (m.param_len,) and m.param_len == 3 * 4 + 4 * 4 * 3 + 2
    x = np.random.default_rng(0).normal(size=(5, 4))
    out, ex = m.forward(p, x), m.expectations(p, x)
    assert out.shape == (5, 2) and ex.shape == (5, 2) and out.dtype == np.float64
    for i in range(5):
        assert np.array_equal(m.forward(p, x[i : i + 1])[0], out[i])
    assert np.all(np.abs(ex) <= 1.0)
    assert [g[0] for g in m.groups] == ["lambda", "theta", "w"]


def test_noise_moves_expectations_towards_zero():
    x = np.full((1, 4), 0.3)
    clean = vqc()
    p = clean.init_params(2)
    e0 = clean.expectations(p, x)
    noisy = vqc(noise={"p": 0.05, "channel": "depolarize"})
    e1 = noisy.expectations(p, x)
    assert np.all(np.abs(e1) < np.abs(e0))
    clean.set_noise(0.05)
    assert np.array_equal(clean.expectations(p, x), e1)


@pytest.mark.parametrize(
    "noise",
    [None, 0.01, {"p": 0.02, "channel": "amplitude-damp", "placement": "per-gate"}, {"p": 5.0, "placement": "hardware"}],
)
def test_vjp_matches_central_differences(noise):
    m = vqc(noise=noise)
    p = m.init_params(3)
    rng = np.random.default_rng(4)
    x, dout = rng.normal(size=(3, 4)), rng.normal(size=(3, 2))
    assert_vjp_matches_central_differences(m, p, x, dout, rng.choice(m.param_len, size=12, replace=False))


def test_a_14_qubit_model_is_statevector_only():
    """Seed 003's lane-change size: noiseless exact and noisy by trajectories, gradients against central
    differences; what needs a 14-qubit density matrix (exact under noise, shots) is refused in one line."""
    m = decohere.VQC(14, layers=2, observables=["Z0", "Z1", "Z2", "Z3"])
    assert m.param_len == 2 * 14 + 3 * 14 * 3 + 4
    p = m.init_params(6)
    rng = np.random.default_rng(7)
    x, dout = rng.normal(size=(2, 14)), rng.normal(size=(2, 4))
    assert_vjp_matches_central_differences(m, p, x, dout, rng.choice(m.param_len, size=6, replace=False))
    t = decohere.VQC(14, layers=2, observables=["Z0", "Z1", "Z2", "Z3"], noise=0.003, estimator="trajectories:3")
    assert np.all(np.abs(t.expectations(p, x)) <= 1.0)
    for kw in [{"noise": 0.003}, {"estimator": "shots:100"}]:
        with pytest.raises(ValueError) as e:
            decohere.VQC(14, layers=2, observables=["Z0", "Z1"], **kw)
        assert "a 14-qubit model has no density matrix" in str(e.value) and "\n" not in str(e.value)


def test_float32_model_returns_float32_and_rounds_like_rust():
    m64, m32 = vqc(noise=0.003), vqc(noise=0.003, precision="float32")
    p = m64.init_params(5)
    x = np.random.default_rng(1).normal(size=(2, 4)).astype(np.float32)
    o32 = m32.forward(p.astype(np.float32), x)
    assert o32.dtype == np.float32
    assert np.allclose(o32, m64.forward(p.astype(np.float32), x), atol=1e-5)


def test_model_equals_the_agents_rust_calls():
    """The same compiled model the agents run: outputs and expectations equal an agent's for its params."""
    agent = decohere.Agent(preset="tfq-tutorial", seed=3, noise=0.003)
    m = decohere.Model({"kind": "vqc", "layers": 5}, 4, 2, noise=0.003)
    obs = np.array([0.01, 0.2, -0.03, 0.1])
    p = agent.params
    assert np.array_equal(m.forward(p, obs[None])[0], agent.q_values(obs))
    assert np.array_equal(m.expectations(p, obs[None])[0], agent.expectations(obs))


def test_an_mlp_has_no_expectations():
    m = decohere.Model({"kind": "mlp", "hidden": [8]}, 4, 2)
    p = m.init_params(0)
    assert m.expectations(p, np.zeros((1, 4))) is None
    assert m.vjp(p, np.zeros((2, 4)), np.ones((2, 2))).shape == (m.param_len,)


@pytest.mark.parametrize(
    "args, message",
    [
        (lambda p: (p[:-1], np.zeros((1, 4))), "params has 93 values, the model has 94"),
        (lambda p: (p, np.zeros((1, 3))), "inputs has shape (1, 3), the model takes (1, 4)"),
        (lambda p: (p, np.zeros(4)), "inputs has shape (4,): expected a matrix (batch, n)"),
        (lambda p: (p, np.array([[0.0, np.nan, 0.0, 0.0]])), "inputs contains nan"),
        (lambda p: (p, np.array([["a", "b", "c", "d"]])), "inputs has dtype <U1"),
        (lambda p: (np.full_like(p, np.inf), np.zeros((1, 4))), "params contains inf"),
    ],
)
def test_bad_arrays_are_refused_in_one_line(args, message):
    m = decohere.Model({"kind": "vqc", "layers": 5}, 4, 2)
    with pytest.raises(ValueError) as e:
        m.forward(*args(m.init_params(0)))
    assert message in str(e.value) and "\n" not in str(e.value)


def test_bad_model_descriptions_are_refused_in_one_line():
    cases = [
        (lambda: decohere.Model({"kind": "vqc", "layers": 5}, 4, 2, noise=0.9), "0.9"),
        (lambda: decohere.Model({"kind": "qnn"}, 4, 2), "qnn"),
        (lambda: decohere.Model({"kind": "vqc", "observables": ["Z7", "Z0"]}, 4, 2), "Z7"),
        (lambda: decohere.Model({"kind": "vqc"}, 4, 2, estimator="magic"), "magic"),
        (lambda: decohere.Model({"kind": "vqc"}, 4, 2, precision="float16"), "float16"),
        (lambda: decohere.Model({"kind": "vqc", "layers": 500}, 4, 2), "500"),
    ]
    for make, word in cases:
        with pytest.raises(ValueError) as e:
            make()
        assert word in str(e.value) and "\n" not in str(e.value), str(e.value)
    m = decohere.Model({"kind": "vqc"}, 4, 2)
    with pytest.raises(ValueError, match="dout has shape"):
        m.vjp(m.init_params(0), np.zeros((2, 4)), np.zeros((2, 3)))


def test_every_kernel_path_gives_the_same_bits():
    """``select_isa`` switches the compiled kernels' vector path; outputs and VJPs keep their bits on each
    path this CPU runs, a path it lacks and an unknown name are refused in one line."""
    m = decohere.VQC(6, layers=3, observables=["Z0Z1", "Z2Z3", "Z4Z5"])
    p = m.init_params(3)
    x = np.random.default_rng(1).normal(size=(8, 6))
    g = np.ones((8, 3))
    paths = ["baseline", "avx2", "avx512"]
    widest = decohere.isa()["widest"]
    try:
        decohere.select_isa("baseline")
        assert decohere.isa()["selected"] == "baseline"
        want = (m.forward(p, x), m.vjp(p, x, g))
        for path in paths[1 : paths.index(widest) + 1] + ["auto"]:
            decohere.select_isa(path)
            assert decohere.isa()["selected"] == (widest if path == "auto" else path)
            got = (m.forward(p, x), m.vjp(p, x, g))
            assert np.array_equal(got[0], want[0]), path
            assert np.array_equal(got[1], want[1]), path
        for path in paths[paths.index(widest) + 1 :]:
            with pytest.raises(ValueError, match=f"this CPU cannot run the {path} kernels"):
                decohere.select_isa(path)
        with pytest.raises(ValueError, match="isa 'sse9' is not a kernel path: allowed are auto, baseline, avx2, avx512"):
            decohere.select_isa("sse9")
    finally:
        decohere.select_isa("auto")
