"""Argument checks at the Python boundary: every refusal is a ValueError with one line naming the argument."""

from __future__ import annotations

import numpy as np


def float_array(name: str, value, ndim: int) -> np.ndarray:
    """`value` as a C-contiguous float64 array of `ndim` dimensions (float32 widens exactly).

    Integers are accepted as numbers; anything else (strings, objects, complex) and non-finite values are
    refused with a message naming `name`.
    """
    arr = np.asarray(value)
    if arr.dtype.kind not in "fiub":
        raise ValueError(f"{name} has dtype {arr.dtype}: expected float32 or float64 numbers")
    if arr.ndim != ndim:
        want = {1: "a vector (n,)", 2: "a matrix (batch, n)"}[ndim]
        raise ValueError(f"{name} has shape {arr.shape}: expected {want}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0]
        raise ValueError(f"{name} contains {bad}: values must be finite")
    return arr


def observation(name: str, value, length: int) -> list:
    """One observation as a list of floats of length `length`."""
    arr = float_array(name, value, 1) if np.ndim(value) == 1 else None
    if arr is None:
        raise ValueError(f"{name} has shape {np.shape(value)}: expected a vector ({length},)")
    if arr.shape[0] != length:
        raise ValueError(f"{name} has shape {arr.shape}: the agent takes ({length},)")
    return arr.tolist()


def result_dtype(precision: str):
    return np.float32 if precision == "f32" else np.float64
