"""Shared helpers: the decohere CLI, as the binary (DECOHERE_BIN, which CI sets) or in-process."""

import json
import os
import subprocess

import pytest

import decohere


def run_cli(*args: str) -> str:
    """Runs ``decohere ARGS``; returns its standard output. With DECOHERE_BIN set, the binary built by cargo
    runs in its own process (an independent build of the same source); otherwise the package's in-process CLI."""
    binary = os.environ.get("DECOHERE_BIN")
    if binary:
        r = subprocess.run([binary, *args], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"decohere {' '.join(args)} failed: {r.stderr.strip()}")
        return r.stdout
    raise RuntimeError("in-process capture needs capfd: use the cli fixture")


@pytest.fixture
def cli(capfd):
    """``cli(*args) -> stdout`` of the decohere command."""

    def go(*args):
        if os.environ.get("DECOHERE_BIN"):
            return run_cli(*args)
        capfd.readouterr()
        decohere.cli(*args)
        return capfd.readouterr().out

    return go


def load_json(path):
    with open(path) as f:
        return json.load(f)
