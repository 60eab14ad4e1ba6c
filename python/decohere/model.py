"""The simulator API: a compiled model under noise, with batched outputs, expectations and exact VJPs."""

from __future__ import annotations

import json
from typing import Optional, Sequence

import numpy as np

from . import _native
from ._checks import float_array, result_dtype


def noise_json(noise) -> str:
    """A noise section as JSON: None (noiseless), a probability, or a dict with p, channel, placement."""
    if noise is None:
        return "{}"
    if isinstance(noise, (int, float)):
        return json.dumps({"p": float(noise)})
    if isinstance(noise, dict):
        return json.dumps(noise)
    raise ValueError(
        f"noise = {noise!r}: give a probability or a dict with p, channel (depolarize, amplitude-damp, "
        "phase-damp, bit-flip) and placement (per-moment, per-gate, or hardware with p the scale)"
    )


def precision_name(precision) -> str:
    """'f64' or 'f32' from 'f64', 'float64', numpy dtypes and the like."""
    names = {"f64": "f64", "float64": "f64", "f32": "f32", "float32": "f32"}
    key = np.dtype(precision).name if not isinstance(precision, str) else precision
    if key not in names:
        raise ValueError(f"precision {precision!r} is not known: allowed are float64 (f64) and float32 (f32)")
    return names[key]


class Model:
    """A compiled decohere model: the re-uploading VQC, the softmax-PQC, the HQC or an MLP.

    ``model`` is a model section as in a TOML config (``{"kind": "vqc", "layers": 5, "encoding": "tanh",
    "observables": ["Z0Z1", "Z2Z3"]}``); a VQC has one qubit per input. ``noise`` is a probability or a dict
    (``{"p": 0.003, "channel": "depolarize", "placement": "per-moment"}``, or ``{"p": 1, "placement":
    "hardware"}`` for hardware-like noise at the default scale); ``estimator`` is ``exact``,
    ``trajectories:N`` or ``shots:N``. Arrays in may be float32 or float64; arrays out have the model's
    precision.
    """

    def __init__(
        self,
        model: dict,
        inputs: int,
        outputs: int,
        noise=None,
        estimator: str = "exact",
        precision="float64",
        critic: bool = False,
        seed: int = 0,
    ):
        if not isinstance(model, dict):
            raise ValueError(f"model = {model!r}: give a dict such as {{'kind': 'vqc', 'layers': 5}}")
        self.precision = precision_name(precision)
        self._dtype = result_dtype(self.precision)
        self._m = _native.Model(
            json.dumps(model), int(inputs), int(outputs), noise_json(noise), str(estimator), self.precision,
            bool(critic), int(seed),
        )

    @property
    def inputs(self) -> int:
        return self._m.inputs

    @property
    def outputs(self) -> int:
        return self._m.outputs

    @property
    def param_len(self) -> int:
        return self._m.param_len

    @property
    def groups(self) -> list:
        """``(name, start, end)`` of each parameter group in the flat layout (e.g. lambda, theta, w)."""
        return self._m.groups

    def init_params(self, seed: int = 0) -> np.ndarray:
        """The model's published initialisation."""
        return self._m.init_params(int(seed)).astype(self._dtype)

    def _args(self, params, inputs):
        p = float_array("params", params, 1)
        x = float_array("inputs", inputs, 2)
        return p, x

    def forward(self, params, inputs) -> np.ndarray:
        """Outputs ``[batch, outputs]`` for inputs ``[batch, inputs]``."""
        return self._m.forward(*self._args(params, inputs)).astype(self._dtype)

    def expectations(self, params, inputs) -> Optional[np.ndarray]:
        """``⟨O_k⟩`` ``[batch, observables]`` before any readout weights; None for a classical model."""
        e = self._m.expectations(*self._args(params, inputs))
        return None if e is None else e.astype(self._dtype)

    def vjp(self, params, inputs, dout) -> np.ndarray:
        """``Σ_i Σ_a dout[i, a] ∂forward[i, a]/∂params``: exact through noise for the exact estimator."""
        p, x = self._args(params, inputs)
        g = float_array("dout", dout, 2)
        return self._m.vjp(p, x, g).astype(self._dtype)

    def set_noise(self, noise) -> None:
        self._m.set_noise(noise_json(noise))

    def set_estimator(self, estimator: str) -> None:
        self._m.set_estimator(str(estimator))


def VQC(
    qubits: int,
    layers: int = 5,
    encoding: str = "tanh",
    observables: Sequence[str] = ("Z0Z1", "Z2Z3"),
    **kwargs,
) -> Model:
    """The re-uploading VQC (seed 003, the TFQ tutorial) on ``qubits`` qubits, one output per observable."""
    obs = list(observables)
    return Model({"kind": "vqc", "layers": layers, "encoding": encoding, "observables": obs}, qubits, len(obs),
                 **kwargs)
