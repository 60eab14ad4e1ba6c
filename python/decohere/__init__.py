"""decohere: exact, fast noisy variational-quantum-circuit reinforcement learning, from Python.

A thin skin over the Rust core and runner that the ``decohere`` CLI uses: the same seed gives the same bits.

- :class:`Model` / :func:`VQC`: the simulator — batched outputs, expectations and exact VJPs through noise.
- :class:`Agent` (:func:`DQN`, :func:`C51`, :func:`REINFORCE`, :func:`A2C`, :func:`PPO`): the agents, on any Gymnasium
  environment, with :func:`train` and :func:`evaluate` or your own loop.
- ``gymnasium.make("decohere/GridWorld-5x5-v0")`` and :class:`DecohereVectorEnv`: decohere's environments.
- :func:`cli`: the ``decohere`` command line in-process (sweeps, training runs, ``eval``).
- ``python -m decohere.tune``: Optuna tuning.
"""

from __future__ import annotations

from . import _native
from .agent import A2C, C51, DQN, PPO, REINFORCE, Agent, Episode, evaluate, run_episode, train
from .envs import DecohereEnv, DecohereVectorEnv, register_all, registered_ids
from .model import VQC, Model

__version__ = "0.1.0"


def cli(*args: str) -> None:
    """Runs the ``decohere`` command line in-process: ``decohere.cli("train", "--preset", "smoke")``."""
    if len(args) == 1 and isinstance(args[0], (list, tuple)):
        args = tuple(args[0])
    _native.cli([str(a) for a in args])


def presets() -> dict:
    """Training preset name → description (``decohere train --list-presets``)."""
    return dict(_native.presets())


def preset_config(name: str) -> dict:
    """A preset's whole training configuration."""
    import json

    return json.loads(_native.preset_config(name))


def isa() -> dict:
    """The vector-instruction path of the compiled engines' kernels: ``{"selected": …, "widest": …}``, each one
    of ``baseline`` (SSE2 on x86-64), ``avx2``, ``avx512``; ``widest`` is the widest this CPU runs."""
    selected, widest = _native.isa()
    return {"selected": selected, "widest": widest}


def select_isa(name: str) -> None:
    """Selects the kernels' path for this process, as the CLI's ``--isa`` does: ``auto`` (the widest this CPU
    runs), ``baseline``, ``avx2`` or ``avx512``. Every path gives the same bits, only speed differs; a path
    this CPU lacks, or another name, raises ``ValueError``."""
    if not isinstance(name, str):
        raise ValueError(f"isa {name!r}: give one of auto, baseline, avx2, avx512")
    _native.select_isa(name)


def env_names() -> list:
    """Every decohere environment name with default options."""
    return _native.env_names()[0]


def env_seed(seed: int) -> int:
    """The training environment's seed of ``decohere train --seed seed`` (to replay a CLI run from Python)."""
    return _native.env_seed(int(seed))


def eval_env_seed(seed: int) -> int:
    """The final evaluation environment's seed of ``decohere train --seed seed``."""
    return _native.eval_env_seed(int(seed))


register_all()

__all__ = [
    "A2C", "C51", "DQN", "PPO", "REINFORCE", "VQC", "Agent", "DecohereEnv", "DecohereVectorEnv", "Episode", "Model",
    "cli", "env_names", "env_seed", "eval_env_seed", "evaluate", "preset_config", "presets", "registered_ids", "run_episode",
    "train",
]
