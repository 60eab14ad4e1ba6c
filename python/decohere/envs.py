"""decohere's environments as Gymnasium environments, registered under the ``decohere/`` namespace.

``gymnasium.make("decohere/GridWorld-5x5-v0")``, ``"decohere/FrozenLake-v1"`` (seed 003's binary encoding;
``encoding="onehot"``, ``slippery=True`` as keyword arguments), ``"decohere/CartPole-v1"`` and the others of
:func:`decohere.env_names`. Observations are float64 vectors within Gymnasium's bounds; the dynamics are the
Rust ones the CLI trains on, golden-tested against Gymnasium's.
"""

from __future__ import annotations

from typing import Optional

import gymnasium as gym
import numpy as np

from . import _native

try:  # Gymnasium >= 1.1 states the autoreset mode in the metadata.
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP = AutoresetMode.NEXT_STEP
except ImportError:  # pragma: no cover - Gymnasium 1.0
    _NEXT_STEP = "NextStep"


def _name(base: str, slippery: bool = False, encoding: Optional[str] = None, options: str = "") -> str:
    parts = [base]
    if slippery:
        parts.append("slippery")
    if encoding not in (None, "binary"):
        parts.append(str(encoding))
    if options:
        parts.extend(o for o in options.split(":") if o)
    return ":".join(parts)


def _spaces(env: "_native.Env"):
    bounds = np.asarray(env.observation_bounds, dtype=np.float64)
    obs = gym.spaces.Box(low=bounds[:, 0], high=bounds[:, 1], dtype=np.float64)
    kind, n, low, high = env.action_space
    if kind == "discrete":
        act = gym.spaces.Discrete(n)
    else:
        act = gym.spaces.Box(low=low, high=high, shape=(n,), dtype=np.float32)
    return obs, act


class DecohereEnv(gym.Env):
    """One decohere environment as a ``gymnasium.Env``. ``name`` is a registry name with options
    (``"FrozenLake-v1:slippery"``), or give ``slippery``/``encoding``/``options`` separately."""

    metadata = {"render_modes": []}

    def __init__(self, name: str, slippery: bool = False, encoding: Optional[str] = None, options: str = "",
                 render_mode=None):
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: decohere's environments do not render")
        full = _name(name, slippery, encoding, options)
        self._env = _native.Env(full, 0)
        self.name = self._env.name
        self.observation_space, self.action_space = _spaces(self._env)
        self.reward_range = (-float("inf"), float("inf"))

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is not None and not (0 <= int(seed) < 2**64):
            raise ValueError(f"seed {seed} is outside 0..2**64")
        obs = self._env.reset(None if seed is None else int(seed))
        return obs, {}

    def step(self, action):
        if isinstance(self.action_space, gym.spaces.Box):
            action = np.asarray(action, dtype=np.float64).reshape(-1).tolist()
        elif isinstance(action, np.ndarray):
            action = action.item()
        obs, reward, terminated, truncated = self._env.step(action)
        return obs, reward, terminated, truncated, {}

    @property
    def native(self) -> "_native.Env":
        """The Rust environment (for :meth:`decohere.Agent.run_episode`-style fast paths)."""
        return self._env


class DecohereVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` decohere environments stepped in one Rust call. Autoreset is Gymnasium's next-step mode
    (``SyncVectorEnv``'s default): the step after an episode ends resets that environment and ignores its
    action. ``reset(seed=s)`` seeds environment ``i`` with ``s + i``, as ``SyncVectorEnv`` does."""

    metadata = {"autoreset_mode": _NEXT_STEP}

    def __init__(self, name: str, num_envs: int, slippery: bool = False, encoding: Optional[str] = None,
                 options: str = ""):
        if int(num_envs) < 1:
            raise ValueError(f"num_envs = {num_envs}: a vector environment needs at least one environment")
        full = _name(name, slippery, encoding, options)
        self._vec = _native.VecEnv(full, int(num_envs), 0)
        one = _native.Env(full, 0)
        self.name = one.name
        self.num_envs = int(num_envs)
        self.single_observation_space, self.single_action_space = _spaces(one)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)

    def reset(self, *, seed=None, options: Optional[dict] = None):
        if isinstance(seed, (list, tuple)):
            raise ValueError("seed: give one int (environment i gets seed + i) or None")
        obs = self._vec.reset(None if seed is None else int(seed))
        return obs, {}

    def step(self, actions):
        if isinstance(self.single_action_space, gym.spaces.Box):
            acts = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1).tolist()
        else:
            acts = np.asarray(actions).reshape(self.num_envs).tolist()
        obs, rewards, terminated, truncated = self._vec.step(acts)
        return obs, rewards, terminated, truncated, {}


def _gym_id(name: str) -> str:
    """The Gymnasium id of a registry name: ``GridWorld-5x5`` → ``decohere/GridWorld-5x5-v0``; names that
    carry a version keep it (``decohere/CartPole-v1``)."""
    base = name.split(":")[0]
    if "-v" in base and base.rsplit("-v", 1)[1].isdigit():
        return f"decohere/{base}"
    return f"decohere/{base}-v0"


def registered_ids() -> dict:
    """Gymnasium id → registry name, for every default name of decohere's registry."""
    names, _ = _native.env_names()
    return {_gym_id(n): n for n in names}


def register_all() -> None:
    """Registers every decohere environment with Gymnasium (done on ``import decohere``)."""
    for gid, name in registered_ids().items():
        if gid in gym.registry:
            continue
        env = _native.Env(name, 0)
        gym.register(
            id=gid,
            entry_point="decohere.envs:DecohereEnv",
            kwargs={"name": name},
            max_episode_steps=None,  # the Rust environment truncates itself at its own limit
            reward_threshold=env.reward_threshold,
            disable_env_checker=True,
            vector_entry_point="decohere.envs:DecohereVectorEnv",
        )
